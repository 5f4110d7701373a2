"""The rollout memo and the run record."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from c2c.llm import CassetteStore, Request, Response
from c2c.memo import Memo
from c2c.runs import RunRecord, RunRecordError


def test_memo_returns_the_same_value_and_computes_once(tmp_path):
    memo, calls = Memo(tmp_path), []

    def compute():
        calls.append(1)
        return {"score": 18, "ticks": 2500, "errors": []}

    content = {"program": "abc", "env": "pong", "seed": 42}
    assert memo.get_or_compute("episode", content, compute) == compute()
    assert memo.get_or_compute("episode", dict(content), compute) == {"score": 18, "ticks": 2500, "errors": []}
    assert len(calls) == 2                               # once through the memo, once directly
    assert memo.get("episode", {**content, "seed": 43}) is None


def test_memo_key_depends_on_content_and_versions(tmp_path, monkeypatch):
    import c2c.memo as m
    a = Memo.key("episode", {"seed": 1})
    assert a != Memo.key("episode", {"seed": 2}) and a != Memo.key("fit", {"seed": 1})
    m.package_versions.cache_clear()
    monkeypatch.setattr(m.metadata, "version", lambda name: "9.9.9")
    assert Memo.key("episode", {"seed": 1}) != a
    m.package_versions.cache_clear()


def test_memo_stores_json_not_pickles(tmp_path):
    memo = Memo(tmp_path)
    memo.put("episode", {"k": 1}, {"score": 3})
    import sqlite3
    con = sqlite3.connect(tmp_path / "cache.db")
    rows = con.execute("select value, mode from Cache").fetchall()
    assert rows and all(b"\x80" not in bytes(v or b"")[:1] for v, _ in rows)   # no pickle header
    with pytest.raises(TypeError):
        memo.put("episode", {"k": 2}, object())         # not JSON: refused, never pickled


def test_memo_can_be_switched_off(tmp_path, monkeypatch):
    monkeypatch.setenv("C2C_MEMO", "off")
    memo, calls = Memo(tmp_path), []
    memo.get_or_compute("x", {}, lambda: calls.append(1) or 1)
    memo.get_or_compute("x", {}, lambda: calls.append(1) or 1)
    assert len(calls) == 2


def test_cache_clear_command(tmp_path):
    memo = Memo(tmp_path)
    memo.put("episode", {"k": 1}, {"score": 3})
    memo.close()
    out = subprocess.run([sys.executable, "-m", "c2c.cli", "cache", "clear", "--dir", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 0 and "cleared 1 memo entry" in out.stdout
    assert len(Memo(tmp_path)) == 0


def test_run_record_is_written_as_it_goes(tmp_path):
    path = tmp_path / "run" / "run.json"
    rec = RunRecord.create(path, kind="discrete", protocol={"game": "tiny", "episodes": 2, "cap": 50})
    assert json.loads(path.read_text())["status"] == "running"
    store = CassetteStore(tmp_path / "c")
    c = store.save(Request.user("p", model="m", max_tokens=9), Response("r", "end_turn",
                   {"input_tokens": 100, "output_tokens": 20}), source="manual", latency_s=None, usage_estimated=True)
    rec.add_exchange(c, "initial policy")
    rec.add_program("def policy(s): return 'noop'\n", exchange=0, digest="d1")
    rec.add_episode({"program": 0, "score": 3, "ticks": 50, "env_steps": 50, "errors": []})
    rec.add_time("llm", 1.5)
    rec.add_time("env", 0.25)
    rec.set_champion({"program": 0, "episode": 0, "score": 3})
    on_disk = RunRecord.load(path.parent)                # a folder finds its run.json
    assert on_disk.totals["calls"] == 1 and on_disk.totals["input_tokens"] == 100
    assert on_disk.totals["tokens_estimated"] is True and on_disk.totals["env_steps"] == 50
    assert on_disk.totals["wall_s"] == {"llm": 1.5, "env": 0.25, "fit": 0.0}
    assert on_disk["exchanges"][0]["key"] == c.key and on_disk["protocol"]["cap"] == 50
    assert on_disk["packages"]["gymnasium"] and on_disk["champion"]["score"] == 3
    rec.finish()
    assert RunRecord.load(path)["status"] == "complete"


def test_run_record_errors_are_clear(tmp_path):
    with pytest.raises(RunRecordError, match="no run record"):
        RunRecord.load(tmp_path / "nothing.json")
    (tmp_path / "x.json").write_text("{}")
    with pytest.raises(RunRecordError, match="not a c2c run record"):
        RunRecord.load(tmp_path / "x.json")
    rec = RunRecord.create(tmp_path / "r.json", kind="discrete", protocol={})
    with pytest.raises(ValueError, match="unknown time kind"):
        rec.add_time("thinking", 1)


COMMANDS = ["llm", "cache", "envs", "synthesize", "replay", "eval", "demo", "transfer", "fit", "eval-fit",
            "latency", "results"]


def test_c2c_help_lists_every_subcommand_on_one_line():
    out = subprocess.run([sys.executable, "-m", "c2c.cli", "--help"], capture_output=True, text=True)
    lines = out.stdout.splitlines()
    for name in COMMANDS:
        assert any(line.strip().startswith(name + " ") for line in lines), name


@pytest.mark.parametrize("name", ["fit", "eval-fit", "latency", "results", "transfer"])
def test_every_subcommand_has_its_own_help(name):
    out = subprocess.run([sys.executable, "-m", "c2c.cli", name, "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "usage: c2c " + name in out.stdout
