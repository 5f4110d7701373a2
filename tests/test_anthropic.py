"""The live backend, through the real anthropic SDK over real HTTP to a loopback server."""
from __future__ import annotations

import pytest

from c2c.llm import LLM, AnthropicBackend, CassetteStore, LLMAuthError, Request
from conftest import message_body

KEY = "sk-ant-api03-TESTKEY-never-store-me-0123456789"
FAST = {"retry-after-ms": "5"}                # the SDK honours it: retries take milliseconds


def key_sent(headers: dict) -> str | None:
    """The key as the SDK sent it (``x-api-key`` or, in newer SDKs, ``authorization: Bearer``)."""
    return headers.get("x-api-key") or headers.get("authorization", "").removeprefix("Bearer ") or None


def request(**kw):
    return Request.user("Write a policy for Pong.", model="claude-haiku-4-5", max_tokens=64, **kw)


def backend(api, retries=2):
    return AnthropicBackend(api_key=KEY, base_url=api.url, max_retries=retries, timeout_s=10)


def test_success_is_parsed_and_recorded(messages_api, tmp_path):
    messages_api.script = [(200, message_body("```python\ndef policy(s):\n    return 'up'\n```"), {})]
    store = CassetteStore(tmp_path)
    c = LLM("record", store, backend(messages_api)).complete(request(temperature=0.7))
    assert c.response.text.startswith("```python") and c.response.stop_reason == "end_turn"
    assert c.response.usage == {"input_tokens": 11, "output_tokens": 7}
    assert c.response.model == "claude-test-1" and c.provenance["source"] == "anthropic"
    assert c.provenance["latency_s"] > 0 and c.provenance["usage_estimated"] is False
    assert c.provenance["base_url"] == messages_api.url           # where it went: provenance, not the key
    sent = messages_api.received[0]
    assert sent["path"] == "/v1/messages"
    assert sent["body"]["model"] == "claude-haiku-4-5" and sent["body"]["max_tokens"] == 64
    assert sent["body"]["messages"] == [{"role": "user", "content": "Write a policy for Pong."}]
    assert sent["body"]["temperature"] == 0.7          # sampling settings reach the API
    assert key_sent(sent["headers"]) == KEY             # the key was used ...
    assert store.verify() == []


def test_no_key_at_all_says_what_to_do(monkeypatch):
    monkeypatch.delenv("ANTHROPIC_API_KEY", raising=False)
    with pytest.raises(LLMAuthError, match="C2C_LLM=replay"):
        AnthropicBackend()(request())


def test_api_key_in_environment_never_reaches_a_cassette(messages_api, tmp_path, monkeypatch):
    monkeypatch.setenv("ANTHROPIC_API_KEY", KEY)
    messages_api.script = [(200, message_body("reply one"), {}), (200, message_body("reply two"), {})]
    store = CassetteStore(tmp_path)
    live = AnthropicBackend(base_url=messages_api.url, max_retries=0, timeout_s=10)   # key from the env
    LLM("record", store, live).complete(request())
    LLM("rewrite", store, live).complete(request(sample=1))
    assert key_sent(messages_api.received[0]["headers"]) == KEY
    files = list(tmp_path.rglob("*"))
    assert len([f for f in files if f.suffix == ".json"]) == 2
    for f in files:
        if f.is_file():
            text = f.read_text()
            assert KEY not in text and "sk-ant-" not in text
            assert "x-api-key" not in text.lower() and "bearer" not in text.lower()
    assert store.verify() == []


def test_stop_sequence_that_ended_the_reply_is_kept(messages_api, tmp_path):
    body = dict(message_body("42", stop_reason="stop_sequence"), stop_sequence="</answer>")
    messages_api.script = [(200, body, {})]
    c = LLM("record", CassetteStore(tmp_path), backend(messages_api)).complete(
        request(stop_sequences=("</answer>",)))
    assert c.response.stop_reason == "stop_sequence" and c.response.stop_sequence == "</answer>"
    assert messages_api.received[0]["body"]["stop_sequences"] == ["</answer>"]


def test_loopback_calls_ignore_proxy_settings(messages_api, tmp_path, monkeypatch):
    import anthropic
    dead = "http://127.0.0.1:9"                       # nothing listens there
    for var in ("HTTP_PROXY", "HTTPS_PROXY", "ALL_PROXY", "http_proxy", "https_proxy", "all_proxy"):
        monkeypatch.setenv(var, dead)
    for var in ("NO_PROXY", "no_proxy"):
        monkeypatch.delenv(var, raising=False)
    messages_api.script = [(200, message_body("through no proxy"), {})]
    # a client that trusts the environment goes to the dead proxy and fails: the settings are live
    plain = anthropic.Anthropic(api_key=KEY, base_url=messages_api.url, max_retries=0, timeout=5)
    with pytest.raises(anthropic.APIConnectionError):
        plain.messages.create(model="m", max_tokens=5, messages=[{"role": "user", "content": "hi"}])
    assert messages_api.received == []
    c = LLM("record", CassetteStore(tmp_path), backend(messages_api, retries=0)).complete(request())
    assert c.response.text == "through no proxy" and len(messages_api.received) == 1
