"""The OpenAI-compatible backend, through the real openai SDK over real HTTP to a loopback server.

The server (conftest's scripted loopback server) answers POST /v1/chat/completions
the way OpenAI, vLLM, llama.cpp and Ollama do.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from c2c.llm import LLM, CassetteStore, LLMAuthError, OpenAIBackend, Request, is_loopback

KEY = "sk-proj-TESTKEY-never-store-me-0123456789abcdef"
FAST = {"retry-after-ms": "5"}                # the SDK honours it: retries take milliseconds
DEAD_PROXY = "http://127.0.0.1:9"             # nothing listens there: a client that uses it fails
POLICY = "```python\ndef policy(state):\n    return 'noop'\n```"


def chat_body(text: str, finish_reason: str = "stop", model: str = "local-model-1", prompt_tokens: int = 11,
              completion_tokens: int = 7, usage: bool = True, **choice_extra) -> dict:
    body = {"id": "chatcmpl-test", "object": "chat.completion", "created": 1700000000, "model": model,
            "choices": [{"index": 0, "message": {"role": "assistant", "content": text},
                         "finish_reason": finish_reason, "logprobs": None, **choice_extra}]}
    if usage:
        body["usage"] = {"prompt_tokens": prompt_tokens, "completion_tokens": completion_tokens,
                         "total_tokens": prompt_tokens + completion_tokens}
    return body


def error_body(kind: str, message: str) -> dict:
    return {"error": {"message": message, "type": kind, "param": None, "code": None}}


def request(**kw):
    return Request.user("Write a policy for Pong.", model="local-model", max_tokens=64, provider="openai", **kw)


def backend(api, retries=2, key=KEY):
    return OpenAIBackend(api_key=key, base_url=api.url + "/v1", max_retries=retries, timeout_s=10)


def test_success_is_parsed_and_recorded(messages_api, tmp_path):
    messages_api.script = [(200, chat_body(POLICY), {})]
    store = CassetteStore(tmp_path)
    c = LLM("record", store, backend(messages_api)).complete(
        request(temperature=0.7, top_p=0.9, stop_sequences=("<END>",), system="Answer in Python."))
    assert c.response.text == POLICY and c.response.stop_reason == "end_turn"
    assert c.response.usage == {"input_tokens": 11, "output_tokens": 7}
    assert c.response.model == "local-model-1" and c.provenance["source"] == "openai"
    assert c.provenance["base_url"] == messages_api.url + "/v1"      # where it was sent: provenance, not key
    assert c.provenance["latency_s"] > 0 and c.provenance["usage_estimated"] is False
    assert c.request.provider == "openai"
    sent = messages_api.received[0]
    assert sent["path"] == "/v1/chat/completions"
    body = sent["body"]
    assert body["model"] == "local-model" and body["max_tokens"] == 64     # a local server reads max_tokens
    assert "max_completion_tokens" not in body
    assert body["messages"] == [{"role": "system", "content": "Answer in Python."},
                                {"role": "user", "content": "Write a policy for Pong."}]
    assert body["temperature"] == 0.7 and body["top_p"] == 0.9 and body["stop"] == ["<END>"]
    assert sent["headers"]["authorization"] == f"Bearer {KEY}"            # the key was used ...
    assert KEY not in store.path(c.key).read_text()                       # ... and not stored
    assert store.verify() == []


def test_openai_itself_gets_max_completion_tokens():
    b = OpenAIBackend(api_key=KEY, base_url="https://api.openai.com/v1")
    sent = {}

    class Fake:
        class chat:
            class completions:
                @staticmethod
                def create(**kw):
                    sent.update(kw)

    b._create(Fake, request(top_k=5))
    assert "max_tokens" not in sent
    assert sent["extra_body"] == {"max_completion_tokens": 64, "top_k": 5}


def test_a_named_stop_string_and_missing_usage(messages_api, tmp_path):
    """vLLM names the stop string that matched; llama.cpp-style servers may send no usage at all."""
    messages_api.script = [(200, chat_body("42", usage=False, stop_reason="</answer>"), {})]
    c = LLM("record", CassetteStore(tmp_path), backend(messages_api)).complete(
        request(stop_sequences=("</answer>",)))
    assert c.response.stop_reason == "stop_sequence" and c.response.stop_sequence == "</answer>"
    assert c.provenance["usage_estimated"] is True and c.response.usage["output_tokens"] == 1


def test_a_local_server_needs_no_key(messages_api, tmp_path, monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    messages_api.script = [(200, chat_body("ok"), {})]
    c = LLM("record", CassetteStore(tmp_path), backend(messages_api, key=None)).complete(request())
    assert c.response.text == "ok"
    assert messages_api.received[0]["headers"]["authorization"] == "Bearer not-needed"


def test_openai_itself_without_a_key_says_what_to_do(monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    with pytest.raises(LLMAuthError, match="OPENAI_API_KEY.*--base-url"):
        OpenAIBackend()(request())


def test_loopback_detection():
    for url in ("http://127.0.0.1:8000/v1", "http://localhost:11434/v1", "http://[::1]:8080", "http://127.5.0.1"):
        assert is_loopback(url), url
    for url in ("https://api.openai.com/v1", "http://10.0.0.5:8000/v1", "http://example.com", None, ""):
        assert not is_loopback(url), url


@pytest.fixture
def dead_proxy(monkeypatch):
    for var in ("HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY", "http_proxy", "https_proxy", "all_proxy"):
        monkeypatch.setenv(var, DEAD_PROXY)
    for var in ("NO_PROXY", "no_proxy"):
        monkeypatch.delenv(var, raising=False)


def test_loopback_calls_ignore_proxy_settings(messages_api, tmp_path, dead_proxy):
    import openai
    messages_api.script = [(200, chat_body("through no proxy"), {})]
    # a client that trusts the environment goes to the dead proxy and fails: the settings are live
    plain = openai.OpenAI(api_key=KEY, base_url=messages_api.url + "/v1", max_retries=0, timeout=5)
    with pytest.raises(openai.APIConnectionError):
        plain.chat.completions.create(model="m", messages=[{"role": "user", "content": "hi"}], max_tokens=5)
    assert messages_api.received == []
    c = LLM("record", CassetteStore(tmp_path), backend(messages_api, retries=0)).complete(request())
    assert c.response.text == "through no proxy" and len(messages_api.received) == 1


# -- end to end: c2c synthesize against a local OpenAI-compatible server ----------------------

def c2c(*args, env):
    return subprocess.run([sys.executable, "-m", "c2c.cli", *args], capture_output=True, text=True, env=env,
                          timeout=300)


def test_synthesize_records_from_a_local_server_then_replays_offline(messages_api, tmp_path):
    messages_api.script = [(200, chat_body(POLICY, model="served-model"), {})]
    cassettes, runs = tmp_path / "cassettes", tmp_path / "runs"
    env = dict(os.environ, C2C_CASSETTES=str(cassettes), C2C_MEMO_DIR=str(tmp_path / "memo"),
               OPENAI_API_KEY=KEY, HTTP_PROXY=DEAD_PROXY, HTTPS_PROXY=DEAD_PROXY, ALL_PROXY=DEAD_PROXY)
    env.pop("C2C_LLM", None)
    url = messages_api.url + "/v1"
    common = ["synthesize", "pong", "--episodes", "2", "--provider", "openai", "--base-url", url, "--model", "M"]
    rec = c2c(*common, "--llm", "record", "--out", str(runs / "recorded"), env=env)
    assert rec.returncode == 0, rec.stderr[-2000:]
    assert len(messages_api.received) == 2                        # one call per episode
    assert messages_api.received[0]["body"]["model"] == "M"
    assert messages_api.received[0]["headers"]["authorization"] == f"Bearer {KEY}"
    store = CassetteStore(cassettes)
    assert len(store.keys()) == 2 and store.verify() == []
    for c in store:
        assert c.request.provider == "openai" and c.request.model == "M"
        assert c.provenance["source"] == "openai" and c.provenance["base_url"] == url
        assert c.response.model == "served-model"
    record = json.loads((runs / "recorded" / "run.json").read_text())
    assert record["status"] == "complete" and record["totals"]["calls"] == 2
    assert [e["answered_by"] for e in record["exchanges"]] == ["served-model"] * 2
    assert not any(e["replayed"] for e in record["exchanges"])

    messages_api.close()                                          # offline from here on
    again = c2c(*common, "--llm", "replay", "--out", str(runs / "replayed"), env=env)
    assert again.returncode == 0, again.stderr[-2000:]
    replayed = json.loads((runs / "replayed" / "run.json").read_text())
    assert [e["key"] for e in replayed["exchanges"]] == [e["key"] for e in record["exchanges"]]
    assert [e["score"] for e in replayed["episodes"]] == [e["score"] for e in record["episodes"]]
    assert all(e["replayed"] for e in replayed["exchanges"])
    assert replayed["totals"]["wall_s"]["llm"] == 0.0             # no replay claims the recording's cost
    check = c2c("replay", str(runs / "recorded"), "--quiet", env=env)
    assert check.returncode == 0 and "replay ok" in check.stdout, check.stderr[-2000:]

    for path in list(cassettes.rglob("*")) + list(runs.rglob("*")):
        if path.is_file():
            text = path.read_text(encoding="utf-8")
            assert KEY not in text and "TESTKEY" not in text


def test_fit_takes_provider_and_base_url(tmp_path):
    """`c2c fit --provider openai --base-url URL` asks for openai-keyed cassettes (replay: no network)."""
    env = dict(os.environ, C2C_CASSETTES=str(tmp_path / "cassettes"), C2C_MEMO_DIR=str(tmp_path / "memo"))
    for var in ("C2C_LLM", "C2C_PROVIDER", "C2C_BASE_URL"):
        env.pop(var, None)
    out = c2c("fit", "invertedpendulum", "--provider", "openai", "--base-url", "http://127.0.0.1:9/v1",
              "--llm", "replay", "--maps", "1", "--no-baseline", "--quiet", "--out", str(tmp_path / "run"),
              env=env)
    assert out.returncode == 3, out.stderr[-2000:]           # a cassette miss
    assert "no cassette for LLM request" in out.stderr and "OPENAI_API_KEY" in out.stderr
