"""One error path: bad input ends in one line on stderr and exit 2, a cassette miss in exit 3.

Every case found so far, through ``c2c.cli.main`` in this process (the env-making cases
need the Atari and MuJoCo extras, as the rest of the suite does).
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from c2c import cli
from c2c.errors import EXIT_BAD_INPUT, EXIT_CASSETTE_MISS, BadOption, BadValue, C2CError, UnknownName, one_line

ROOT = Path(__file__).resolve().parents[1]
PONG_RUN = ROOT / "fixtures" / "runs" / "pong"
GOOD = "def policy(state):\n    return 'noop'\n"


def run(capsys, *argv) -> tuple[int, str]:
    rc = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    return rc, err


def _one_line_error(err: str, command: str) -> str:
    lines = [line for line in err.splitlines() if line.strip() and "A.L.E" not in line and "Stella" not in line]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"c2c {command}: "), lines[0]
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture
def files(tmp_path):
    (tmp_path / "good.py").write_text(GOOD)
    (tmp_path / "latin1.py").write_bytes(b"# caf\xe9\ndef policy(s):\n    return 'noop'\n")
    (tmp_path / "empty_run").mkdir()
    (tmp_path / "broken_run").mkdir()
    (tmp_path / "broken_run" / "run.json").write_text("{not json")
    (tmp_path / "other_run").mkdir()
    (tmp_path / "other_run" / "run.json").write_text(json.dumps({"format": "something-else"}))
    return tmp_path


CASES = [
    # (name, argv with {tmp} for the temporary folder, command, words the message must contain)
    ("missing run folder", ["replay", "{tmp}/nowhere"], "replay", "no run record"),
    ("folder without a record", ["replay", "{tmp}/empty_run"], "replay", "no run record"),
    ("malformed record", ["replay", "{tmp}/broken_run"], "replay", "run.json"),
    ("record of another format", ["replay", "{tmp}/other_run"], "replay", "format"),
    ("missing program file", ["eval", "{tmp}/nothing.py", "--env", "flappy"], "eval", "no program file"),
    ("program file not UTF-8", ["eval", "{tmp}/latin1.py", "--env", "flappy"], "eval", "not UTF-8"),
    ("program path is a folder", ["eval", "{tmp}", "--env", "flappy"], "eval", "folder"),
    ("unknown env", ["eval", "{tmp}/good.py", "--env", "flapy"], "eval", "Did you mean flappy"),
    ("unknown game", ["synthesize", "pongg", "--out", "{tmp}/out"], "synthesize", "unknown environment"),
    ("unknown task", ["fit", "halfcheeta", "--out", "{tmp}/out"], "fit", "unknown environment"),
    ("not a MuJoCo task", ["fit", "pong", "--out", "{tmp}/out"], "fit", "not a MuJoCo task"),
    ("option the env lacks", ["synthesize", "flappy", "--env-options", '{"colour": 1}', "--out", "{tmp}/out"],
     "synthesize", "has no option(s) colour"),
    ("bad option value", ["synthesize", "flappy", "--env-options", '{"variant": "upside"}', "--out", "{tmp}/out"],
     "synthesize", "unknown flappy variant"),
    ("malformed --env-options", ["synthesize", "flappy", "--env-options", "{variant: 1}", "--out", "{tmp}/out"],
     "synthesize", "not valid JSON"),
    ("--env-options not an object", ["synthesize", "flappy", "--env-options", "[1]", "--out", "{tmp}/out"],
     "synthesize", "JSON object"),
    ("unknown --llm mode", ["synthesize", "flappy", "--llm", "replayy", "--out", "{tmp}/out"], "synthesize",
     "unknown LLM mode"),
    ("--episodes 0", ["synthesize", "flappy", "--episodes", "0", "--out", "{tmp}/out"], "synthesize",
     "episodes must be"),
    ("--episodes negative", ["synthesize", "flappy", "--episodes", "-3", "--out", "{tmp}/out"], "synthesize",
     "episodes must be"),
    ("negative seed", ["synthesize", "flappy", "--seed", "-1", "--out", "{tmp}/out"], "synthesize",
     "seed must be"),
    ("negative eval seed", ["eval", "{tmp}/good.py", "--env", "flappy", "--seeds", "-2"], "eval", "--seeds"),
    ("missing stored champion", ["eval-fit", "{tmp}/champion.json"], "eval-fit", "no stored champion"),
    ("unknown --conventions", None, None, None),
]


@pytest.mark.parametrize("name, argv, command, words", [c for c in CASES if c[1] is not None],
                         ids=[c[0] for c in CASES if c[1] is not None])
def test_bad_input_exits_2_with_one_line(capsys, files, name, argv, command, words):
    rc, err = run(capsys, *[a.replace("{tmp}", str(files)) for a in argv])
    assert rc == EXIT_BAD_INPUT, err
    assert words in _one_line_error(err, command)
    assert not (files / "out").exists()              # nothing was started: no run record saying "running"


def test_record_mode_with_no_key_says_so(capsys, files, monkeypatch):
    monkeypatch.delenv("ANTHROPIC_API_KEY", raising=False)
    rc, err = run(capsys, "synthesize", "flappy", "--llm", "record", "--sample", "9999", "--episodes", "1",
                  "--out", files / "out")
    assert rc == EXIT_BAD_INPUT
    assert "ANTHROPIC_API_KEY" in _one_line_error(err.split("\r")[-1], "synthesize")


def test_an_unreachable_api_says_where(capsys, files, monkeypatch):
    monkeypatch.setenv("OPENAI_API_KEY", "sk-test-unused")
    rc, err = run(capsys, "synthesize", "flappy", "--llm", "record", "--provider", "openai",
                  "--base-url", "http://127.0.0.1:9/v1", "--sample", "9999", "--episodes", "1",
                  "--out", files / "out")
    assert rc == EXIT_BAD_INPUT
    assert "127.0.0.1:9" in _one_line_error(err.split("\r")[-1], "synthesize")


def test_a_cassette_miss_exits_3_with_one_line(capsys, files, monkeypatch):
    rc, err = run(capsys, "synthesize", "flappy", "--llm", "replay", "--sample", "9999", "--episodes", "1",
                  "--out", files / "out")
    assert rc == EXIT_CASSETTE_MISS
    line = _one_line_error(err.split("\r")[-1], "synthesize")
    assert "no cassette" in line and "sample: recorded" in line


def test_a_corrupt_cassette_given_to_llm_show(capsys, tmp_path):
    store = tmp_path / "cassettes"
    store.mkdir()
    key = "v1-" + "ab" * 16
    (store / f"{key}.json").write_text("{half a cassette")
    rc, err = run(capsys, "llm", "--cassettes", store, "show", key[:10])
    assert rc == EXIT_BAD_INPUT
    assert key in _one_line_error(err, "llm")


def test_debug_shows_the_traceback(files):
    from c2c.runs import RunRecordError
    with pytest.raises(RunRecordError, match="no run record"):
        cli.main(["--debug", "replay", str(files / "nowhere")])


def test_help_documents_the_exit_codes(capsys):
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    out = capsys.readouterr().out
    for code in ("0 ", "1 ", "2 ", "3 ", "75 ", "130 "):
        assert f"\n  {code}" in out
    assert "--debug" in out


def test_unknown_conventions_is_refused_by_argparse(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["eval", "x.py", "--env", "pong", "--conventions", "paper"])
    assert e.value.code == 2 and "invalid choice: 'paper'" in capsys.readouterr().err


def test_error_kinds_are_also_the_builtin_exceptions():
    assert issubclass(UnknownName, KeyError) and issubclass(BadOption, TypeError)
    assert issubclass(BadValue, ValueError) and str(UnknownName("said as given")) == "said as given"
    from c2c.llm import CassetteError, CassetteMiss
    from c2c.program import ProgramError
    from c2c.runs import RunRecordError
    for kind in (CassetteError, CassetteMiss, ProgramError, RunRecordError):
        assert issubclass(kind, C2CError)
    assert CassetteMiss.exit_code == EXIT_CASSETTE_MISS
    assert one_line(C2CError("first.\nsecond\nthird")) == "first. second; third"


def test_a_replay_with_a_missing_cassette_keeps_the_recorded_run(capsys, tmp_path, monkeypatch):
    """A cassette miss in `c2c replay` exits 3 and leaves the recorded run as it was."""
    run_copy = tmp_path / "pong"
    shutil.copytree(PONG_RUN, run_copy)
    cassettes = tmp_path / "cassettes"
    cassettes.mkdir()
    before = (run_copy / "run.json").read_bytes()
    monkeypatch.setenv("C2C_CASSETTES", str(cassettes))
    rc, err = run(capsys, "replay", run_copy, "--quiet")
    assert rc == EXIT_CASSETTE_MISS and "no cassette" in err
    assert (run_copy / "run.json").read_bytes() == before
