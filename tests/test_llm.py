"""The LLM boundary: keys, the cassette store, the modes, and the manual flow."""
from __future__ import annotations

import json
import multiprocessing as mp
import os
import subprocess
import sys

import pytest

import hashlib
from pathlib import Path

from c2c.llm import (LLM, CassetteError, CassetteMiss, CassetteStore, PendingAnswer, PromptChanged, Request,
                     Response, answer_pending, canonical_json, cut_to_request, estimate_tokens, request_key)
from c2c.runs import RunRecord

MODEL = "claude-haiku-4-5"
ME = "test-answerer-1"
SHIPPED = Path(__file__).resolve().parents[1] / "cassettes"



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
    {"top_p": 0.9}, {"stop_sequences": ("```",)}, {"provider": "openai"},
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
    (dict(model="m", messages=({"role": "user", "content": "x"},), max_tokens=5, provider="cohere"), "provider"),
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
    c = answer_pending(store, key, reply, answered_by=ME)
    assert c.response.text == reply and c.provenance["source"] == "manual"
    assert c.response.stop_reason == "end_turn" and not c.response.truncated
    assert c.provenance["usage_estimated"] is True and c.provenance["answered_by"] == ME
    assert c.provenance["prompt_sha256"] == hashlib.sha256(prompt.encode("utf-8")).hexdigest()
    assert c.response.usage == {"input_tokens": estimate_tokens(prompt), "output_tokens": estimate_tokens(reply)}
    assert store.pending_keys() == []
    assert LLM("manual", store).complete(req(prompt)).response.text == reply   # a hit now
    assert LLM("replay", store).complete(req(prompt)).response.text == reply


def test_answering_a_key_with_nothing_pending_is_refused(tmp_path):
    with pytest.raises(KeyError, match="no prompt is pending"):
        answer_pending(CassetteStore(tmp_path), "v1-0000", "reply", answered_by=ME)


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
    refused = c2c(*root, "answer", "v1-ffffffff", str(reply), "--answered-by", ME)
    assert refused.returncode == 2 and "refused" in refused.stderr
    nobody = c2c(*root, "answer", key[:12], str(reply))
    assert nobody.returncode == 2 and "--answered-by" in nobody.stderr and key in store.pending_keys()
    ok = c2c(*root, "answer", key[:12], str(reply), "--answered-by", ME)
    assert ok.returncode == 0, ok.stderr
    assert store.load(key).response.text == "A verbatim reply.\n\n  with spacing  \n"
    assert store.load(key).provenance["answered_by"] == ME
    again = c2c(*root, "answer", key, str(reply), "--answered-by", ME)
    assert again.returncode == 2                          # nothing pending any more
    shown = c2c(*root, "show", key[:10])
    assert shown.returncode == 0 and "Please answer me." in shown.stdout and "verbatim" in shown.stdout
    assert f"answered by: {ME}" in shown.stdout
    assert c2c(*root, "verify").returncode == 0


def test_cli_verify_fails_and_names_bad_files(tmp_path):
    (tmp_path / "v1-deadbeef.json").write_text("{}")
    out = c2c("llm", "--cassettes", str(tmp_path), "verify")
    assert out.returncode == 1 and "v1-deadbeef.json" in out.stderr


def test_shipped_cassettes_verify():
    out = c2c("llm", "verify")
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("ok: ") and "BAD" not in out.stdout + out.stderr


def test_every_shipped_reply_is_within_its_requests_limit():
    """Breakout was re-recorded under the enforced max_tokens: no shipped reply is one the API could not give."""
    assert CassetteStore(SHIPPED).limit_findings() == []
    strict = c2c("llm", "verify", "--strict")
    assert strict.returncode == 0, strict.stdout + strict.stderr
    assert "OVER " not in strict.stdout


def test_every_shipped_key_is_recomputed_from_its_stored_request():
    """Adding the openai provider changed no anthropic request's canonical form, so no key moved."""
    paths = sorted(SHIPPED.glob("v1-*.json"))
    assert len(paths) >= 70
    for path in paths:
        data = json.loads(path.read_text(encoding="utf-8"))
        request = Request.from_dict(data["request"])
        assert request.provider == "anthropic"
        assert canonical_json(request.to_dict()) == canonical_json(data["request"])
        assert request_key(request) == data["key"] == path.stem
        # and a loaded reply writes back the same response form (no new field in older cassettes)
        assert Response.from_dict(data["response"]).to_dict() == data["response"]


# -- manual answers obey the request ----------------------------------------------------

def test_token_estimate_is_ceil_of_characters_over_four():
    assert [estimate_tokens("x" * n) for n in (0, 1, 4, 5, 8, 9)] == [0, 1, 1, 2, 2, 3]
    assert estimate_tokens("ünï") == 1                               # characters, not bytes


def test_cut_to_request_cuts_like_the_api():
    r = Request.user("p", model=MODEL, max_tokens=3, stop_sequences=("STOP", "##"))
    assert cut_to_request(r, "abcdefghijkl") == ("abcdefghijkl", "end_turn", None)      # 12 chars = 3 tokens
    assert cut_to_request(r, "abcdefghijklm") == ("abcdefghijkl", "max_tokens", None)   # 13 chars = 4 tokens
    assert cut_to_request(r, "ab##cdSTOP") == ("ab", "stop_sequence", "##")             # the first one wins
    assert cut_to_request(r, "STOxSTOP#") == ("STOx", "stop_sequence", "STOP")
    nested = Request.user("p", model=MODEL, max_tokens=100, stop_sequences=("abcdef", "cd"))
    # "cd" is completed (at 5) before "abcdef", which began earlier, ends (at 7): generation stops at "cd"
    assert cut_to_request(nested, "xabcdefy") == ("xab", "stop_sequence", "cd")
    assert cut_to_request(nested, "xabcxdef") == ("xabcxdef", "end_turn", None)
    # the stop sequence would end past the limit: the limit comes first
    assert cut_to_request(r, "abcdefghiSTOP") == ("abcdefghiSTO", "max_tokens", None)


def test_a_manual_reply_over_max_tokens_is_stored_cut_and_truncated(tmp_path):
    store = CassetteStore(tmp_path)
    request = Request.user("Write a policy.", model=MODEL, max_tokens=10)
    with pytest.raises(PendingAnswer) as e:
        LLM("manual", store).complete(request)
    reply = "```python\n" + "x = 1\n" * 40 + "```\n"
    c = answer_pending(store, e.value.key, reply, answered_by=ME)
    assert c.response.truncated and c.response.stop_reason == "max_tokens"
    assert c.response.text == reply[:40] and estimate_tokens(c.response.text) == 10
    assert estimate_tokens(reply[:41]) == 11                          # the longest prefix within the limit
    assert c.response.usage["output_tokens"] == 10
    assert c.provenance["cut"] == {"reason": "max_tokens", "chars_given": len(reply), "chars_kept": 40,
                                   "rule": "estimate_tokens: ceil(characters / 4)"}
    data = json.loads(store.path(c.key).read_text())
    assert data["response"]["truncated"] is True
    assert LLM("replay", store).complete(request).response.text == reply[:40]
    assert store.limit_findings() == []                               # cut and flagged: nothing to report


def test_a_manual_reply_is_cut_before_a_stop_sequence(tmp_path):
    store = CassetteStore(tmp_path)
    request = Request.user("Answer.", model=MODEL, max_tokens=100, stop_sequences=("</answer>",))
    key = store.add_pending(request)
    c = answer_pending(store, key, "<answer>42</answer> and more", answered_by=ME)
    assert c.response.text == "<answer>42" and c.response.stop_reason == "stop_sequence"
    assert c.response.stop_sequence == "</answer>" and not c.response.truncated
    assert json.loads(store.path(key).read_text())["response"]["stop_sequence"] == "</answer>"


def test_verify_lists_replies_over_their_limit_apart_from_integrity(tmp_path):
    store = CassetteStore(tmp_path)
    small = Request.user("p", model=MODEL, max_tokens=2, stop_sequences=("END",))
    store.save(small, Response("much too long a reply", "end_turn"), source="manual", latency_s=None,
               usage_estimated=True)
    store.save(Request.user("q", model=MODEL, max_tokens=50, stop_sequences=("END",)),
               Response("fine END not", "end_turn"), source="manual", latency_s=None, usage_estimated=True)
    store.save(Request.user("r", model=MODEL, max_tokens=2), Response("cut but flagged", "max_tokens"),
               source="manual", latency_s=None, usage_estimated=True)
    # a real API recording is judged by its reported count, not the estimate
    store.save(Request.user("s", model=MODEL, max_tokens=2), Response("long words only", "end_turn",
               {"input_tokens": 1, "output_tokens": 2}), source="anthropic", latency_s=0.1, usage_estimated=False)
    assert store.verify() == []
    found = store.limit_findings()
    assert len(found) == 2
    assert any(small.key in f and "max_tokens is 2" in f for f in found)
    assert any("stop sequence 'END'" in f for f in found)
    out = c2c("llm", "--cassettes", str(tmp_path), "verify")
    assert out.returncode == 0 and out.stdout.count("\nOVER ") == 2
    assert c2c("llm", "--cassettes", str(tmp_path), "verify", "--strict").returncode == 1


# -- provenance and the exact hand-off ---------------------------------------------------

def test_answered_by_is_required(tmp_path):
    store = CassetteStore(tmp_path)
    key = store.add_pending(req())
    for nobody in ("", "  ", None):
        with pytest.raises(ValueError, match="answered_by"):
            answer_pending(store, key, "reply", answered_by=nobody)
    assert store.pending_keys() == [key] and store.keys() == []


def test_a_reply_for_another_prompt_text_is_refused(tmp_path):
    store = CassetteStore(tmp_path)
    key = store.add_pending(req("The current prompt."))
    stale = hashlib.sha256(b"An older prompt.").hexdigest()
    with pytest.raises(PromptChanged, match="sha256"):
        answer_pending(store, key, "reply", answered_by=ME, prompt_sha256=stale)
    assert store.keys() == [] and store.pending_keys() == [key]
    good = hashlib.sha256(b"The current prompt.").hexdigest()
    c = answer_pending(store, key, "reply", answered_by=ME, prompt_sha256=good.upper())
    assert c.provenance["prompt_sha256"] == good


def test_pending_export_writes_exact_text_and_sidecar(tmp_path):
    store = CassetteStore(tmp_path / "cassettes")
    one = req("Exact prompt\r\nwith CRLF, trailing spaces   \nand ünïcode\n")
    many = Request(model=MODEL, max_tokens=77, system="Be brief.", stop_sequences=("```",),
                   messages=({"role": "user", "content": "Hi"}, {"role": "assistant", "content": "Hello"},
                             {"role": "user", "content": "Policy?"}))
    for r in (one, many):
        store.add_pending(r)
    out = tmp_path / "handoff"
    listed = c2c("llm", "--cassettes", str(store.root), "pending", "--export", str(out))
    assert listed.returncode == 0, listed.stderr
    text = (out / f"{one.key}.txt").read_bytes()
    assert text == one.messages[0]["content"].encode("utf-8")            # byte for byte
    side = json.loads((out / f"{one.key}.json").read_text())
    assert side["key"] == one.key and side["model"] == MODEL and side["max_tokens"] == 4000
    assert side["stop_sequences"] == [] and side["sha256"] == hashlib.sha256(text).hexdigest()
    multi = (out / f"{many.key}.txt").read_text(encoding="utf-8")
    assert multi == "[system]\nBe brief.\n\n[user]\nHi\n\n[assistant]\nHello\n\n[user]\nPolicy?"
    assert json.loads((out / f"{many.key}.json").read_text())["stop_sequences"] == ["```"]


def test_cli_answer_checks_the_sidecar_and_the_hash(tmp_path):
    store = CassetteStore(tmp_path / "cassettes")
    r = req("Prompt to hand off.")
    store.add_pending(r)
    other = req("Another prompt.")
    store.add_pending(other)
    out = tmp_path / "handoff"
    assert c2c("llm", "--cassettes", str(store.root), "pending", "--export", str(out)).returncode == 0
    reply = tmp_path / "reply.txt"
    reply.write_text("def policy(s): return 'noop'\n")
    root = ["llm", "--cassettes", str(store.root), "answer"]
    wrong_side = c2c(*root, r.key, str(reply), "--answered-by", ME, "--sidecar", str(out / f"{other.key}.json"))
    assert wrong_side.returncode == 2 and "is for" in wrong_side.stderr
    stale = c2c(*root, r.key, str(reply), "--answered-by", ME, "--prompt-sha256", "ab" * 32)
    assert stale.returncode == 2 and "sha256" in stale.stderr and store.keys() == []
    itself = c2c(*root, r.key, str(out / f"{r.key}.txt"), "--answered-by", ME)
    assert itself.returncode == 2 and "the prompt itself" in itself.stderr
    # the prompt changes under the sidecar: a hand edit of the exported hash stands in for that
    side = json.loads((out / f"{r.key}.json").read_text())
    changed = dict(side, sha256=hashlib.sha256(b"Prompt to hand off, edited.").hexdigest())
    (tmp_path / "changed.json").write_text(json.dumps(changed))
    refused = c2c(*root, r.key, str(reply), "--answered-by", ME, "--sidecar", str(tmp_path / "changed.json"))
    assert refused.returncode == 2 and "has sha256" in refused.stderr
    ok = c2c(*root, r.key, str(reply), "--answered-by", ME, "--sidecar", str(out / f"{r.key}.json"))
    assert ok.returncode == 0, ok.stderr
    c = store.load(r.key)
    assert c.provenance["prompt_sha256"] == side["sha256"] and c.provenance["answered_by"] == ME


def test_an_edited_pending_file_is_refused(tmp_path):
    store = CassetteStore(tmp_path)
    key = store.add_pending(req("Original."))
    path = store.pending_path(key)
    data = json.loads(path.read_text())
    data["request"]["messages"][0]["content"] = "Edited."
    path.write_text(json.dumps(data))
    with pytest.raises(CassetteError, match="edited"):
        answer_pending(store, key, "reply", answered_by=ME)


# -- providers and base URLs -----------------------------------------------------------

def test_provider_is_part_of_the_key_and_base_url_is_not(tmp_path):
    a, o = req(), req(provider="openai")
    assert a.key != o.key
    store = CassetteStore(tmp_path)
    backend = ScriptedBackend("from the local server")
    c = LLM("record", store, backend, provider="openai", base_url="http://127.0.0.1:1/v1").complete(req())
    assert c.key == o.key and c.request.provider == "openai"          # the LLM's provider decides
    again = LLM("replay", store, provider="openai", base_url="http://elsewhere:8000/v1").complete(req())
    assert again.response.text == "from the local server" and again.replayed
    with pytest.raises(CassetteMiss):
        LLM("replay", store).complete(req())                          # the anthropic request was never recorded


def test_provider_comes_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("C2C_PROVIDER", "openai")
    monkeypatch.setenv("C2C_BASE_URL", "http://127.0.0.1:9/v1")
    llm = LLM("replay", CassetteStore(tmp_path))
    assert llm.provider == "openai" and llm.base_url == "http://127.0.0.1:9/v1"
    assert llm.backend.name == "openai" and llm.backend.base_url == "http://127.0.0.1:9/v1"
    monkeypatch.setenv("C2C_PROVIDER", "opneai")
    with pytest.raises(ValueError, match="anthropic, openai"):
        LLM("replay", CassetteStore(tmp_path))


# -- run records: honest costs -------------------------------------------------------------

def test_replayed_calls_are_booked_apart_from_recorded_ones(tmp_path):
    store = CassetteStore(tmp_path / "c")
    first = LLM("record", store, ScriptedBackend("a")).complete(req())
    assert first.replayed is False
    hit = LLM("replay", store).complete(req())
    assert hit.replayed is True and "replayed" not in json.loads(store.path(hit.key).read_text())
    rec = RunRecord.create(tmp_path / "run.json", kind="discrete", protocol={"game": "tiny"})
    rec.add_time("llm", 2.0)
    rec.add_exchange(first, "initial")
    rec.add_time("llm", 0.5)
    rec.add_exchange(hit, "revision")
    rec.add_time("env", 1.0)
    rec.save()
    wall = RunRecord.load(tmp_path / "run.json").totals["wall_s"]
    assert wall == {"llm": 2.0, "env": 1.0, "fit": 0.0, "llm_replayed": 0.5}
    ex = RunRecord.load(tmp_path / "run.json")["exchanges"]
    assert [e["replayed"] for e in ex] == [False, True]
    assert ex[0]["provider"] == "anthropic" and ex[0]["model"] == MODEL


def test_wall_time_accumulates_across_resumes_of_an_unfinished_run(tmp_path):
    path = tmp_path / "run.json"
    protocol = {"game": "tiny", "episodes": 3, "llm_mode": "manual"}
    rec = RunRecord.create(path, kind="discrete", protocol=protocol)
    rec.add_time("env", 1.25)
    rec.add_time("llm", 0.5)
    rec.finish("interrupted")                               # e.g. stopped at a pending manual answer
    again = RunRecord.create(path, kind="discrete", protocol=dict(protocol, llm_mode="record"))
    again.add_time("env", 0.75)
    again.finish("complete")
    done = RunRecord.load(path)
    assert done.totals["wall_s"]["env"] == 2.0 and done.totals["wall_s"]["llm"] == 0.5
    assert done["sessions"] == 2
    # a finished run started again is a new run; so is another protocol
    fresh = RunRecord.create(path, kind="discrete", protocol=protocol)
    assert fresh.totals["wall_s"]["env"] == 0.0 and fresh["sessions"] == 1
    fresh.add_time("env", 3.0)
    fresh.finish("interrupted")
    other = RunRecord.create(path, kind="discrete", protocol=dict(protocol, episodes=4))
    assert other.totals["wall_s"]["env"] == 0.0


def test_results_show_who_answered_beside_the_model_asked(tmp_path):
    from c2c import results
    store = CassetteStore(tmp_path / "c")
    new = answer_pending(store, store.add_pending(req("one")), "r1", answered_by="claude-opus-4-1 (helper)")
    old = store.save(req("two"), Response("r2", "end_turn"), source="manual", latency_s=None,
                     usage_estimated=True)                     # as the shipped cassettes: no answered_by
    rec = RunRecord.create(tmp_path / "run" / "run.json", kind="discrete",
                           protocol={"game": "pong", "model": MODEL})
    rec.add_exchange(new, "initial")
    rec.add_exchange(old, "revision")
    rec.data["exchanges"][1].pop("answered_by")                # a record written before it was kept
    assert results.models(rec, store) == {"model": MODEL, "answered_by": {"claude-opus-4-1 (helper)": 1,
                                                                          "unknown (manual)": 1}}
    row = results.discrete_row(rec.path)
    assert row["model"] == MODEL
    text = results.models_table({"discrete": [row], "continuous": []})
    assert "claude-opus-4-1 (helper) (1 calls)" in text and MODEL in text


def test_results_say_who_answered_every_shipped_run():
    """Runs stored before answered_by was kept say "unknown (manual)"; newer ones name the answerer."""
    from c2c import results
    for path in results.discrete_paths():
        row = results.discrete_row(path)
        assert sum(row["answered_by"].values()) == row["total_calls"]
        if row["name"] in ("pong", "flappy"):                    # recorded before answered_by existed
            assert row["answered_by"] == {"unknown (manual)": row["total_calls"]}
        else:
            assert "unknown (manual)" not in row["answered_by"] and all(row["answered_by"])
