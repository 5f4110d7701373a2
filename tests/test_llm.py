"""The LLM boundary: keys, the cassette store, the modes, and the manual flow."""
from __future__ import annotations

import json
import multiprocessing as mp
import os
import subprocess
import sys

import pytest

from c2c.llm import (LLM, CassetteError, CassetteMiss, CassetteStore, PendingAnswer, Request, Response,
                     answer_pending, canonical_json, request_key)

MODEL = "claude-haiku-4-5"


def req(prompt="Write a policy.", **kw):
    return Request.user(prompt, model=MODEL, max_tokens=4000, **kw)


class ScriptedBackend:
    """A backend that answers from a list (the live one is tested over HTTP in test_anthropic.py)."""

    name = "anthropic"

    def __init__(self, *texts):
        self.texts = list(texts)
        self.calls = 0

    def __call__(self, request):
        self.calls += 1
        text = self.texts[min(self.calls, len(self.texts)) - 1]
        return Response(text=text, stop_reason="end_turn", usage={"input_tokens": 3, "output_tokens": 2},
                        model=request.model), 0.01


# -- the key ---------------------------------------------------------------------------

def test_canonical_json_is_sorted_compact_utf8():
    assert canonical_json({"b": 1, "a": "é"}) == '{"a":"é","b":1}'.encode("utf-8")


def test_key_is_stable_and_versioned():
    k = request_key(req())
    assert k.startswith("v1-") and len(k) == 3 + 32
    assert k == request_key(req())                      # same request, same key
    assert k == request_key(Request.from_dict(json.loads(json.dumps(req().to_dict()))))


@pytest.mark.parametrize("change", [
    {"prompt": "Write a policy!"}, {"sample": 1}, {"temperature": 0.5}, {"system": "be brief"},
    {"top_p": 0.9}, {"stop_sequences": ("```",)},
])
def test_key_changes_with_anything_the_request_asks(change):
    prompt = change.pop("prompt", "Write a policy.")
    assert request_key(req(prompt, **change)) != request_key(req())


def test_key_ignores_environment_machine_and_time(tmp_path):
    code = ("from c2c.llm import Request, request_key;"
            "print(request_key(Request.user('Write a policy.', model='claude-haiku-4-5', max_tokens=4000)))")
    env = dict(os.environ, ANTHROPIC_API_KEY="sk-ant-api03-abcdefghijklmnop", TZ="Asia/Tokyo",
               HOSTNAME="elsewhere", LANG="C")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == request_key(req())


def test_temperature_int_and_float_give_one_key():
    assert request_key(req(temperature=1)) == request_key(req(temperature=1.0))


@pytest.mark.parametrize("bad, words", [
    (dict(model="", messages=({"role": "user", "content": "x"},), max_tokens=5), "model"),
    (dict(model="m", messages=(), max_tokens=5), "at least one message"),
    (dict(model="m", messages=({"role": "robot", "content": "x"},), max_tokens=5), "role"),
    (dict(model="m", messages=({"role": "user", "content": "x"},), max_tokens=0), "max_tokens"),
    (dict(model="m", messages=({"role": "user", "content": "x"},), max_tokens=5, sample=-1), "sample"),
    (dict(model="m", messages=({"role": "user", "content": "x"},), max_tokens=5, provider="openai"), "provider"),
])
def test_bad_requests_are_refused_clearly(bad, words):
    with pytest.raises(ValueError, match=words):
        Request(**bad)


# -- the store -------------------------------------------------------------------------

def test_store_writes_readable_pretty_json_with_provenance(tmp_path):
    store = CassetteStore(tmp_path)
    r = req()
    c = store.save(r, Response("```python\ndef policy(s): return 'noop'\n```", "end_turn",
                               {"input_tokens": 5, "output_tokens": 9}, MODEL),
                   source="anthropic", latency_s=1.234567, usage_estimated=False)
    path = tmp_path / f"{c.key}.json"
    text = path.read_text()
    assert text.startswith("{\n  ")                    # pretty-printed
    data = json.loads(text)
    assert data["request"]["messages"][0]["content"] == "Write a policy."
    assert data["provenance"]["source"] == "anthropic"
    assert data["provenance"]["latency_s"] == 1.2346
    assert data["provenance"]["usage"] == {"input_tokens": 5, "output_tokens": 9}
    assert data["provenance"]["usage_estimated"] is False
    assert "recorded_at" in data["provenance"]
    assert store.load(c.key).response.text.startswith("```python")
    assert not list(tmp_path.glob(".*.tmp"))           # no temporary file left behind


def test_invalid_json_names_the_file(tmp_path):
    store = CassetteStore(tmp_path)
    c = store.save(req(), Response("hi", "end_turn"), source="manual", latency_s=None, usage_estimated=True)
    (tmp_path / f"{c.key}.json").write_text("{ not json")
    with pytest.raises(CassetteError, match=c.key):
        store.load(c.key)
    problems = store.verify()
    assert len(problems) == 1 and c.key in problems[0] and "not valid JSON" in problems[0]


def test_edited_request_no_longer_matches_its_key(tmp_path):
    store = CassetteStore(tmp_path)
    c = store.save(req(), Response("hi", "end_turn"), source="manual", latency_s=None, usage_estimated=True)
    path = tmp_path / f"{c.key}.json"
    data = json.loads(path.read_text())
    data["request"]["messages"][0]["content"] = "Write a better policy."
    path.write_text(json.dumps(data))
    with pytest.raises(CassetteError, match="no longer matches its key"):
        store.load(c.key)
    assert any(c.key in p for p in store.verify())


def test_store_refuses_to_write_a_credential(tmp_path, monkeypatch):
    monkeypatch.setenv("ANTHROPIC_API_KEY", "sk-ant-api03-SECRETSECRETSECRET")
    store = CassetteStore(tmp_path)
    with pytest.raises(CassetteError, match="refusing"):
        store.save(req("my key is sk-ant-api03-SECRETSECRETSECRET"), Response("ok", "end_turn"),
                   source="manual", latency_s=None, usage_estimated=True)
    assert store.keys() == []


def test_verify_flags_a_credential_planted_in_a_file(tmp_path):
    store = CassetteStore(tmp_path)
    c = store.save(req(), Response("ok", "end_turn"), source="manual", latency_s=None, usage_estimated=True)
    path = tmp_path / f"{c.key}.json"
    data = json.loads(path.read_text())
    data["provenance"]["headers"] = {"x-api-key": "whatever"}
    path.write_text(json.dumps(data, indent=2))
    problems = store.verify()
    assert len(problems) == 1 and "credential" in problems[0]


def _writer(root, worker, n):
    store = CassetteStore(root)
    for i in range(n):
        store.save(req(f"prompt {i % 7}", sample=worker), Response(f"reply {worker}-{i}", "end_turn"),
                   source="manual", latency_s=None, usage_estimated=True)
        store.save(req(f"shared {i}"), Response(f"from {worker}", "end_turn"),
                   source="manual", latency_s=None, usage_estimated=True)


def test_two_processes_writing_at_once_lose_nothing(tmp_path):
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_writer, args=(tmp_path, w, 40)) for w in range(2)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    store = CassetteStore(tmp_path)
    assert store.verify() == []
    # 7 distinct prompts per worker (2 workers) + 40 prompts both wrote: all present, all whole
    assert len(store.keys()) == 2 * 7 + 40
    assert not list(tmp_path.glob(".*.tmp"))


# -- the modes --------------------------------------------------------------------------

def test_replay_is_the_default_and_never_calls(tmp_path, monkeypatch):
    monkeypatch.delenv("C2C_LLM", raising=False)
    backend = ScriptedBackend("x")
    llm = LLM(store=CassetteStore(tmp_path), backend=backend)
    assert llm.mode == "replay"
    with pytest.raises(CassetteMiss):
        llm.complete(req())
    assert backend.calls == 0


def test_mode_comes_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("C2C_LLM", "manual")
    assert LLM(store=CassetteStore(tmp_path)).mode == "manual"
    monkeypatch.setenv("C2C_LLM", "recrod")
    with pytest.raises(ValueError, match="replay, record, rewrite, live, manual"):
        LLM(store=CassetteStore(tmp_path))


def test_replay_miss_names_key_nearest_and_difference(tmp_path):
    store = CassetteStore(tmp_path)
    LLM("record", store, ScriptedBackend("a")).complete(req("The ball is at x=10. Move.\nMore text."))
    asked = req("The ball is at x=12. Move.\nMore text.")
    with pytest.raises(CassetteMiss) as e:
        LLM("replay", store).complete(asked)
    msg = str(e.value)
    assert asked.key in msg
    assert "Nearest recorded request" in msg
    assert "x=10" in msg and "x=12" in msg and "character 18" in msg
    assert "C2C_LLM=record" in msg and "C2C_LLM=manual" in msg


def test_record_calls_once_then_replays(tmp_path):
    store, backend = CassetteStore(tmp_path), ScriptedBackend("first", "second")
    a = LLM("record", store, backend).complete(req())
    b = LLM("record", store, backend).complete(req())
    c = LLM("replay", store).complete(req())
    assert backend.calls == 1
    assert a.response.text == b.response.text == c.response.text == "first"
    assert c.provenance["source"] == "anthropic"


def test_rewrite_always_calls_and_overwrites(tmp_path):
    store, backend = CassetteStore(tmp_path), ScriptedBackend("first", "second")
    LLM("record", store, backend).complete(req())
    LLM("rewrite", store, backend).complete(req())
    assert backend.calls == 2
    assert LLM("replay", store).complete(req()).response.text == "second"


def test_live_calls_and_stores_nothing(tmp_path):
    store, backend = CassetteStore(tmp_path), ScriptedBackend("live one")
    c = LLM("live", store, backend).complete(req())
    assert c.response.text == "live one" and store.keys() == []


def test_manual_mode_writes_the_exact_prompt_and_stops(tmp_path):
    store = CassetteStore(tmp_path)
    prompt = "Exact prompt\nwith two lines and ünïcode ```fences```\n"
    with pytest.raises(PendingAnswer) as e:
        LLM("manual", store).complete(req(prompt))
    key = e.value.key
    assert f"c2c llm answer {key}" in str(e.value)
    assert store.prompt_path(key).read_bytes() == prompt.encode("utf-8")
    assert store.pending_keys() == [key] and store.keys() == []
    reply = "Here:\n```python\ndef policy(state):\n    return 'noop'\n```\n"
    c = answer_pending(store, key, reply)
    assert c.response.text == reply and c.provenance["source"] == "manual"
    assert c.provenance["usage_estimated"] is True
    assert store.pending_keys() == []
    assert LLM("manual", store).complete(req(prompt)).response.text == reply   # a hit now
    assert LLM("replay", store).complete(req(prompt)).response.text == reply


def test_answering_a_key_with_nothing_pending_is_refused(tmp_path):
    with pytest.raises(KeyError, match="no prompt is pending"):
        answer_pending(CassetteStore(tmp_path), "v1-0000", "reply")


# -- the CLI ---------------------------------------------------------------------------

def c2c(*args, cwd=None, env=None):
    return subprocess.run([sys.executable, "-m", "c2c.cli", *args], capture_output=True, text=True,
                          cwd=cwd, env=env)


def test_cli_manual_round_trip(tmp_path):
    store = CassetteStore(tmp_path / "cassettes")
    with pytest.raises(PendingAnswer) as e:
        LLM("manual", store).complete(req("Please answer me."))
    key = e.value.key
    root = ["llm", "--cassettes", str(store.root)]
    out = c2c(*root, "pending")
    assert out.returncode == 0 and key in out.stdout
    reply = tmp_path / "reply.txt"
    reply.write_text("A verbatim reply.\n\n  with spacing  \n")
    refused = c2c(*root, "answer", "v1-ffffffff", str(reply))
    assert refused.returncode == 2 and "refused" in refused.stderr
    ok = c2c(*root, "answer", key[:12], str(reply))
    assert ok.returncode == 0, ok.stderr
    assert store.load(key).response.text == "A verbatim reply.\n\n  with spacing  \n"
    again = c2c(*root, "answer", key, str(reply))
    assert again.returncode == 2                          # nothing pending any more
    shown = c2c(*root, "show", key[:10])
    assert shown.returncode == 0 and "Please answer me." in shown.stdout and "verbatim" in shown.stdout
    assert c2c(*root, "verify").returncode == 0


def test_cli_verify_fails_and_names_bad_files(tmp_path):
    (tmp_path / "v1-deadbeef.json").write_text("{}")
    out = c2c("llm", "--cassettes", str(tmp_path), "verify")
    assert out.returncode == 1 and "v1-deadbeef.json" in out.stderr


def test_shipped_cassettes_verify():
    out = c2c("llm", "verify")
    assert out.returncode == 0, out.stderr
