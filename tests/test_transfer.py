"""The transfer study: zero-shot on each variant, refit where it fails; same result on any workers."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from c2c import transfer
from c2c.cli import transfer as transfer_cli
from c2c.parallel import SerialExecutor, make_executor

ROOT = Path(__file__).resolve().parents[1]
FLAPPY_RUN = ROOT / "fixtures/runs/flappy/run.json"
SMALL_CAP = 3000
VARIANTS = ["heavy", "narrow", "inverted"]


@pytest.fixture(scope="module")
def champion() -> str:
    return transfer.load_program(FLAPPY_RUN)


def test_study_is_the_same_serial_and_on_two_workers(champion):
    serial = transfer.transfer(champion, VARIANTS, "coordinate", budget=20_000,
                               executor=SerialExecutor(), cap=SMALL_CAP)
    with make_executor("process", 2) as pool:
        parallel = transfer.transfer(champion, VARIANTS, "coordinate", budget=20_000,
                                     executor=pool, cap=SMALL_CAP)
        cma = transfer.transfer(champion, ["narrow"], "cma", budget=10_000, executor=pool, cap=SMALL_CAP)
    assert serial == parallel
    rows = {r["variant"]: r for r in serial["rows"]}
    assert rows["heavy"]["zero_shot"] == SMALL_CAP and rows["heavy"]["refit"] is None
    assert rows["narrow"]["zero_shot"] < SMALL_CAP and rows["narrow"]["refit"] > rows["narrow"]["zero_shot"]
    assert rows["inverted"]["env_steps"] > 0
    assert cma == transfer.transfer(champion, ["narrow"], "cma", budget=10_000,
                                    executor=SerialExecutor(), cap=SMALL_CAP)
    text = transfer.table(serial)
    assert "narrow" in text and "(survives unchanged)" in text


def test_unknown_variant_and_method_are_refused(champion):
    with pytest.raises(ValueError, match="unknown variant"):
        transfer.transfer(champion, ["sideways"], executor=SerialExecutor())
    with pytest.raises(ValueError, match="unknown refit method"):
        transfer.transfer(champion, ["heavy"], "annealing", executor=SerialExecutor())


def test_cli_writes_the_results_and_the_command(tmp_path, champion, capsys):
    prog = tmp_path / "p.py"
    prog.write_text(champion)
    out = tmp_path / "t.json"
    parser = argparse.ArgumentParser()
    transfer_cli.add_arguments(parser)
    args = parser.parse_args([str(prog), "--variants", "narrow", "--refit", "coordinate", "--budget",
                              "30000", "--workers", "1", "--out", str(out)])
    assert transfer_cli.run_cli(args) == 0
    data = json.loads(out.read_text())
    assert data["command"].startswith("c2c transfer ") and "--budget 30000" in data["command"]
    assert data["format"] == transfer.FORMAT and len(data["champions"]) == 1
    assert data["champions"][0]["from"] == str(prog) and data["champions"][0]["source"] == champion
    row = data["champions"][0]["studies"]["coordinate"]["rows"][0]
    assert row["variant"] == "narrow" and row["refit"] > row["zero_shot"]
    assert "narrow" in capsys.readouterr().out


def test_several_programs_are_each_studied_and_a_bad_one_is_named(tmp_path, champion, capsys):
    first, second, bad = tmp_path / "a.py", tmp_path / "b.py", tmp_path / "bad.py"
    first.write_text(champion)
    second.write_text(champion.replace("def policy", "LABEL = 2\n\ndef policy", 1))
    bad.write_text("def policy(state):\n    return __import__('os')\n")
    parser = argparse.ArgumentParser()
    transfer_cli.add_arguments(parser)
    out = tmp_path / "t.json"
    args = parser.parse_args([str(first), str(second), "--variants", "heavy", "--workers", "1", "--out", str(out)])
    assert transfer_cli.run_cli(args) == 0
    data = json.loads(out.read_text())
    assert [c["from"] for c in data["champions"]] == [str(first), str(second)]
    assert all(c["studies"]["coordinate"]["rows"][0]["variant"] == "heavy" for c in data["champions"])
    assert data["command"].startswith(f"c2c transfer {first} {second} ")
    args = parser.parse_args([str(first), str(bad), "--variants", "heavy", "--workers", "1"])
    assert transfer_cli.run_cli(args) == 2 and str(bad) in capsys.readouterr().err


def test_an_old_single_program_file_still_reads():
    old = {"format": "c2c-transfer-1", "command": "c2c transfer x", "program": {"from": "x", "source": "s"},
           "studies": {"coordinate": {"rows": []}}}
    assert transfer.champions(old) == [{"from": "x", "source": "s", "studies": {"coordinate": {"rows": []}}}]
    with pytest.raises(ValueError, match="not a c2c transfer file"):
        transfer.champions({"format": "nope"})


def test_cli_refuses_cma_without_a_budget(tmp_path, champion, capsys):
    parser = argparse.ArgumentParser()
    transfer_cli.add_arguments(parser)
    args = parser.parse_args([str(FLAPPY_RUN), "--refit", "cma"])
    assert transfer_cli.run_cli(args) == 2
    assert "budget" in capsys.readouterr().err


def test_stored_study_is_consistent():
    path = ROOT / "fixtures/transfer/flappy.json"
    data = json.loads(path.read_text())
    assert data["command"].startswith("c2c transfer ")
    for study in (s for ch in transfer.champions(data) for s in ch["studies"].values()):
        assert [r["variant"] for r in study["rows"]] == list(transfer.ALL_EIGHT)
        for r in study["rows"]:
            assert (r["refit"] is None) == (r["zero_shot"] == study["cap"])
            if r["refit"] is not None:
                assert r["refit"] >= r["zero_shot"] and r["env_steps"] > 0
