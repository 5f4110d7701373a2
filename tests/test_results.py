"""The results table reads the recorded fixtures (never pasted numbers) and labels the paper's figures."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from c2c import results
from c2c.runs import RunRecord

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
RUN_NAMES = [p.parent.name for p in results.discrete_paths(FIXTURES / "runs")]


@pytest.fixture(scope="module")
def collected():
    return results.collect()


@pytest.mark.parametrize("name", RUN_NAMES)
def test_discrete_rows_are_read_from_the_run_records(collected, name):
    rec = RunRecord.load(FIXTURES / "runs" / name)
    row = next(r for r in collected["discrete"] if r["run"] == str(rec.path))
    assert row["game"] == rec["protocol"]["game"]
    assert row["total_calls"] == rec.totals["calls"] == len(rec["exchanges"])
    assert row["total_tokens"] == sum(e["input_tokens"] + e["output_tokens"] for e in rec["exchanges"])
    ch = rec["champion"]
    if ch:
        c = row["champion"]
        assert (c["score"], c["ticks"], c["calls"], c["env_steps_before"]) == (
            ch["score"], ch["ticks"], ch["calls"], ch["env_steps_before"])
        assert c["tokens"] <= row["total_tokens"]
        assert c["tokens_estimated"] == any(e["usage_estimated"] for e in rec["exchanges"][:ch["calls"]])
    assert row["fresh"] is None                          # not re-evaluated unless asked


def test_tables_label_the_paper_and_flag_estimated_tokens(collected):
    text = results.table(collected)
    flowing = " ".join(text.split())                      # notes are wrapped
    for row in collected["discrete"]:
        assert row["name"] in text
        if row["paper"]:
            assert row["paper"]["text"] in flowing
    if any(r["tokens_estimated"] for r in collected["discrete"]):
        assert "* estimated token counts" in text
    assert "The paper's Atari table (its columns)" in text
    json.dumps(collected)


def test_tables_fit_a_notebook_output_and_keep_their_columns(collected):
    from c2c.texttable import format_table
    text = results.table(collected)
    assert max(len(line) for line in text.splitlines()) <= 115    # JupyterLab shows ~120 characters
    assert format_table(["name", "n"], [["a-long-name", 5], ["b", 12345]]) == [
        "name" + " " * 13 + "n", "a-long-name" + " " * 6 + "5", "b" + " " * 12 + "12345"]
    # every row of the continuous table puts its return under the header's "return"
    lines = results.continuous_table(collected).splitlines()
    header = lines[1]
    end = header.index("return") + len("return")
    for line in lines[2:2 + len(collected["continuous"])]:
        assert line[end - 1] != " " and (len(line) == end or line[end] == " "), line


@pytest.mark.skipif(not results.TRANSFER.is_file(), reason="no stored transfer study")
def test_transfer_table_reads_the_study(collected):
    from c2c import transfer
    study = json.loads(results.TRANSFER.read_text(encoding="utf-8"))
    t = collected["transfer"]
    stored = transfer.champions(study)
    assert len(t["champions"]) == len(stored) >= 1
    for mine, theirs in zip(t["champions"], stored):
        assert mine["methods"] == list(theirs["studies"]) and mine["from"] == theirs["from"]
        for method, s in theirs["studies"].items():
            for r in s["rows"]:
                row = next(x for x in mine["rows"] if x["variant"] == r["variant"])
                assert row["zero_shot"] == r["zero_shot"]
                assert row[method] == {"refit": r["refit"], "env_steps": r["env_steps"], "moved": r["moved"]}
        assert len(mine["rows"]) == 8
        inverted = next(x for x in mine["rows"] if x["variant"] == "inverted")
        assert inverted["paper"] == results.PAPER_TRANSFER["inverted"]
    text = results.transfer_table(collected)
    assert "paper: " in text and all(c["name"] in text for c in t["champions"])


def test_continuous_rows_read_the_stored_champions(collected):
    for row in collected["continuous"]:
        stored = json.loads(Path(row["file"]).read_text(encoding="utf-8"))
        assert row["test_median"] == stored["test"]["median_return"]
        assert row["fit_env_steps"] == stored["fit_env_steps"]
        # the paper's figure sits beside feature maps only, never beside the raw-observation baseline
        assert (row["paper"] is None) == (stored["features"] != "feature_map")


HOVER = '''\
def policy(state):
    bird = objects(state).get("bird")
    return "flap" if bird is not None and bird.y > 300 else "noop"
'''


def test_reevaluate_plays_the_champion_again(tmp_path):
    rec = RunRecord.create(tmp_path / "hover" / "run.json", kind="discrete",
                           protocol={"game": "flappy", "env_options": {}, "seed": 42, "fallback": "noop"})
    index = rec.add_program(HOVER, exchange=None)
    rec.set_champion({"episode": 0, "program": index, "score": 0, "ticks": 0, "fallbacks": 0, "calls": 0,
                      "env_steps_before": 0})
    fresh = results.replay_champion(rec)
    assert fresh["ticks"] > 50 and fresh["stopped"] is None
    row = results.discrete_row(rec.path, reevaluate=True)
    assert row["fresh"] == fresh                          # deterministic: the same episode again
    text = results.discrete_table({"reevaluated": True, "discrete": [row]})
    assert "fresh score" in text
    assert any(line.split()[-2:] == [str(fresh["score"]), str(fresh["ticks"])] for line in text.splitlines())


def test_command_writes_json(tmp_path, capsys):
    from c2c import cli
    out = tmp_path / "results.json"
    assert cli.main(["results", "--json", str(out)]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["format"] == results.FORMAT and data["reevaluated"] is False
    assert "Atari scores" in capsys.readouterr().out
