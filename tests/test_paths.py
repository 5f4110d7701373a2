"""Cassettes and fixtures are found without the checkout: flags, $C2C_*, the current folder, installed data."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from c2c import memo, paths

ROOT = Path(__file__).resolve().parents[1]


def test_the_order_explicit_env_cwd_checkout(tmp_path, monkeypatch):
    monkeypatch.delenv("C2C_CASSETTES", raising=False)
    monkeypatch.delenv("C2C_FIXTURES", raising=False)
    monkeypatch.chdir(tmp_path)
    assert paths.cassettes() == ROOT / "cassettes" and paths.fixtures() == ROOT / "fixtures"
    (tmp_path / "fixtures").mkdir()
    assert paths.fixtures() == tmp_path / "fixtures"                 # the current folder first
    monkeypatch.setenv("C2C_FIXTURES", str(tmp_path / "elsewhere"))
    assert paths.fixtures() == tmp_path / "elsewhere"
    assert paths.fixtures(tmp_path / "given") == tmp_path / "given"
    assert not paths.is_installed_copy(ROOT / "cassettes")


def test_the_package_links_the_shipped_data():
    assert (paths.INSTALLED / "cassettes").resolve() == (ROOT / "cassettes").resolve()
    assert (paths.INSTALLED / "fixtures" / "runs" / "pong" / "run.json").is_file()


def test_the_memo_is_off_for_its_real_user_too(tmp_path, monkeypatch):
    m = memo.Memo(tmp_path / "memo")
    m.put("episode", {"a": 1}, {"score": 3})
    assert m.get("episode", {"a": 1}) == {"score": 3}
    monkeypatch.setenv("C2C_MEMO", "off")
    assert m.get("episode", {"a": 1}) is None
    m.put("episode", {"b": 2}, {"score": 4})
    monkeypatch.delenv("C2C_MEMO")
    assert m.get("episode", {"b": 2}) is None and len(m) == 1


def test_a_non_editable_install_replays_from_any_folder(tmp_path):
    """`pip install .` (not editable) carries the recorded runs; replay and results work from another folder."""
    target = tmp_path / "site"
    built = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target),
                            str(ROOT)], capture_output=True, text=True, timeout=900)
    assert built.returncode == 0, built.stderr[-3000:]
    assert (target / "c2c" / "_data" / "fixtures" / "runs" / "flappy-3" / "run.json").is_file()
    assert len(list((target / "c2c" / "_data" / "cassettes").glob("*.json"))) == len(
        list((ROOT / "cassettes").glob("*.json")))
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith("C2C_")}
    env.update(PYTHONPATH=str(target), C2C_MEMO="off")
    where = subprocess.run([sys.executable, "-c", "import c2c, c2c.paths as p; print(c2c.__file__); "
                            "print(p.cassettes()); print(p.fixtures())"], cwd=work, env=env,
                           capture_output=True, text=True, check=True).stdout.split()
    assert all(w.startswith(str(target)) for w in where), where
    run = target / "c2c" / "_data" / "fixtures" / "runs" / "flappy-3"
    out = subprocess.run([sys.executable, "-m", "c2c", "replay", str(run), "--quiet"], cwd=work, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "replay ok: all 20 episodes reproduce" in out.stdout
    out = subprocess.run([sys.executable, "-m", "c2c", "synthesize", "flappy", "--llm", "manual", "--sample", "77",
                          "--episodes", "1", "--out", str(work / "run")], cwd=work, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 2 and "for replay only" in out.stderr               # installed cassettes are read-only
