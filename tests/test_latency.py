"""The decision-latency protocol: states, repeats, median/p5/p95, the PPO skip path, the LLM row."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pytest

from c2c import latency
from c2c.cli import latency as latency_cli
from c2c.envs import make
from c2c.llm import CassetteStore, Request, Response
from c2c.runs import RunRecord

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"

# A Flappy policy that holds the bird around mid-screen: it lives until the first pipe (a short episode).
HOVER = '''\
def policy(state):
    bird = objects(state).get("bird")
    return "flap" if bird is not None and bird.y > 300 else "noop"
'''


class FakeClock:
    """A nanosecond clock that only moves when a stub policy says so."""

    def __init__(self):
        self.now = 0

    def __call__(self) -> int:
        return self.now


def test_each_state_is_timed_repeats_times_and_the_median_is_kept():
    clock, calls = FakeClock(), []

    def stub(state):                # costs exactly `state` ns, except a 1000x outlier on its 3rd call
        calls.append(state)
        clock.now += state * (1000 if calls.count(state) == 3 else 1)

    per_state = latency.time_per_state(stub, [10, 20, 30], repeats=5, clock=clock)
    assert per_state == [10, 20, 30]                    # the median ignores the outlier
    assert calls == [10] * 5 + [20] * 5 + [30] * 5       # every state, `repeats` times, in order


def test_summary_is_median_and_interpolated_percentiles_in_seconds():
    s = latency.summarize(list(range(1, 101)))          # 1..100 ns
    assert s["median_s"] == pytest.approx(50.5e-9)
    assert s["p5_s"] == pytest.approx(5.95e-9)           # index 0.05 * 99 = 4.95 -> 5 + 0.95
    assert s["p95_s"] == pytest.approx(95.05e-9)
    with pytest.raises(ValueError):
        latency.summarize([])


def test_measure_row_counts_states_and_repeats():
    clock = FakeClock()

    def stub(state):
        clock.now += 1000

    row = latency.measure("stub", stub, list(range(7)), repeats=3, clock=clock)
    assert (row["states"], row["repeats"], row["source"]) == (7, 3, "measured")
    assert row["median_s"] == row["p5_s"] == row["p95_s"] == pytest.approx(1e-6)
    with pytest.raises(ValueError):
        latency.time_per_state(stub, [1], repeats=0, clock=clock)


def test_evenly_spreads_and_keeps_short_lists():
    assert latency.evenly(list(range(10)), 5) == [0, 2, 4, 6, 8]
    assert latency.evenly([1, 2], 5) == [1, 2]


def tiny_run(tmp_path: Path, source: str = HOVER) -> Path:
    rec = RunRecord.create(tmp_path / "hover" / "run.json", kind="discrete",
                           protocol={"game": "flappy", "env_options": {}, "seed": 42, "fallback": "noop"})
    index = rec.add_program(source, exchange=None)
    rec.set_champion({"episode": 0, "program": index, "score": 0, "ticks": 0, "fallbacks": 0, "calls": 1,
                      "env_steps_before": 0})
    return rec.path


def test_champion_states_are_its_own_and_deterministic(tmp_path):
    run = tiny_run(tmp_path)
    first = latency.discrete_champion(run, states=40)
    again = latency.discrete_champion(run, states=40)
    assert first["ticks"] > 40 and len(first["states"]) == 40
    assert first["states"] == again["states"]             # the same episode, the same states
    reset, _ = make("flappy").reset(seed=42)
    assert first["states"][0] == reset                   # the episode starts at the run's reset state
    pipe_x = [s["pipe"][0][0] for s in first["states"]]
    assert len(set(pipe_x)) > 20                         # spread over the episode, not one moment
    per_state = latency.time_program(first["source"], "policy", [[s] for s in first["states"][:5]], repeats=2)
    assert len(per_state) == 5 and all(ns > 0 for ns in per_state)    # timed in its contained child


def test_run_measures_each_discrete_champion_and_labels_the_paper(tmp_path):
    run = tiny_run(tmp_path)
    empty = tmp_path / "none"
    empty.mkdir()
    result = latency.run(states=10, repeats=2, ppo=False, runs=run.parents[1], continuous=empty, cassettes=empty)
    measured = [r for r in result["rows"] if r["source"] == "measured"]
    assert [r["name"] for r in measured] == ["flappy champion policy(state) (run hover)"]
    assert measured[0]["states"] == 10 and measured[0]["repeats"] == 2
    assert measured[0]["median_s"] > 0 and measured[0]["p5_s"] <= measured[0]["median_s"] <= measured[0]["p95_s"]
    paper = [r for r in result["rows"] if r["source"] == "paper"]
    assert all(r["name"].startswith("paper: ") for r in paper)
    assert result["ratios"] == []                        # no PPO row, no ratio
    json.dumps(result)                                    # JSON-able as written by --json
    assert "flappy champion" in latency.table(result)


def test_ppo_skips_cleanly_without_torch(monkeypatch):
    monkeypatch.setitem(sys.modules, "torch", None)       # `import torch` now raises ImportError
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)
    why = latency.ppo_missing()
    assert why and "stable-baselines3" in why and ".[ppo]" in why
    rows = latency.ppo_rows(states=5, repeats=1)
    assert [r["source"] for r in rows] == ["skipped", "skipped"]
    assert all(r["median_s"] is None and r["note"] == f"PPO skipped: {why}" for r in rows)
    controller = {"name": "c", "kind": "controller", "source": "measured", "median_s": 1e-6, "p5_s": 1e-6,
                  "p95_s": 1e-6}
    assert latency.ratios([controller, *rows]) == []
    text = latency.table({"states": 5, "repeats": 1, "rows": [controller, *rows], "ratios": []})
    assert "PPO skipped" in text


@pytest.mark.skipif(latency.ppo_missing() is not None, reason="the ppo extra is not installed")
def test_ppo_rows_time_both_networks_and_give_ratios():
    rows = latency.ppo_rows(states=3, repeats=1)
    assert [(r["source"], r["states"]) for r in rows] == [("measured", 3), ("measured", 3)]
    controller = {"name": "c", "kind": "controller", "source": "measured", "median_s": 1e-9}
    ratios = latency.ratios([controller, *rows])
    assert [q["ppo"] for q in ratios] == [latency.CNN, latency.MLP]
    assert ratios[0]["ratio"] == pytest.approx(rows[0]["median_s"] / 1e-9)


def test_llm_row_uses_api_cassettes_only_and_otherwise_the_paper(tmp_path):
    assert [(r["source"], r["median_s"]) for r in latency.llm_rows(tmp_path)] == [("paper", latency.PAPER_LLM_S)]
    store = CassetteStore(tmp_path)
    for i, (source, seconds) in enumerate((("anthropic", 2.0), ("anthropic", 4.0), ("manual", None))):
        store.save(Request.user(f"prompt {i}", model="m", max_tokens=10), Response("ok", "end_turn"),
                   source=source, latency_s=seconds, usage_estimated=source == "manual")
    rows = latency.llm_rows(tmp_path)
    assert [r["source"] for r in rows] == ["recorded", "paper"]
    assert rows[0]["states"] == 2 and rows[0]["median_s"] == pytest.approx(3.0)


CHAMPION = FIXTURES / "continuous" / "halfcheetah_example_champion.json"


@pytest.mark.skipif(not CHAMPION.is_file(), reason="no stored continuous champion")
def test_continuous_champion_is_timed_on_its_own_states():
    ch = latency.continuous_champion(CHAMPION, states=4)
    assert len(ch["states"]) == 4 and ch["kind"] == "feature map"
    assert [t for _, t in ch["states"]] == [0, 250, 500, 750]   # evenly over the 1,000-step episode
    per_state = latency.time_champion(ch, repeats=2)
    assert len(per_state) == 4 and all(ns > 0 for ns in per_state)


def test_command_line_options():
    parser = argparse.ArgumentParser()
    latency_cli.add_arguments(parser)
    args = parser.parse_args([])
    assert (args.states, args.repeats, args.json, args.python) == (latency.DEFAULT_STATES, latency.DEFAULT_REPEATS,
                                                                   None, [])
    args = parser.parse_args(["--python", "/a", "--python", "/b"])
    assert args.python == ["/a", "/b"]
    args = parser.parse_args(["--states", "0"])
    assert latency_cli.run_cli(args) == 2


def test_programs_time_in_a_child_interpreter_and_label_it(tmp_path):
    run = tiny_run(tmp_path)
    ch = latency.discrete_champion(run, states=6)
    phi = {"task": "toy", "source": "def terms(state, t):\n    return [state['a'][0] * t, 1.0]\n",
           "states": [({"a": [float(i)]}, i) for i in range(4)]}
    programs = latency.child_programs([ch], [phi, {"task": "toy", "source": None, "states": []}])
    assert [p["name"] for p in programs] == ["flappy champion policy(state) (run hover)",
                                             "toy feature map phi(o, t) only"]
    rows = latency.python_rows(sys.executable, programs, repeats=2)
    assert [r["source"] for r in rows] == ["measured", "measured"]
    assert [r["states"] for r in rows] == [6, 4]
    assert rows[0]["name"].startswith("flappy champion policy(state) (run hover) [CPython ")
    assert rows[0]["python"]["executable"] and rows[1]["kind"] == "feature map"
    assert all(0 < r["p5_s"] <= r["median_s"] <= r["p95_s"] for r in rows)
    json.dumps(rows)


def test_an_interpreter_that_cannot_run_the_child_gives_skipped_rows_saying_why(tmp_path):
    programs = [{"name": "p", "kind": "controller", "entry": "policy", "source": HOVER, "args": [[{}]]}]
    missing = str(tmp_path / "no-such-python")
    rows = latency.python_rows(missing, programs)
    assert [r["source"] for r in rows] == ["skipped"] and missing in rows[0]["note"]
    not_python = tmp_path / "false-python"
    not_python.write_text("#!/bin/sh\necho 'unsupported' >&2\nexit 3\n")
    not_python.chmod(0o755)
    rows = latency.python_rows(str(not_python), programs)
    assert rows[0]["source"] == "skipped" and "exit 3" in rows[0]["note"] and "unsupported" in rows[0]["note"]


def test_the_child_side_needs_no_numpy():
    code = ("import sys; sys.modules['numpy'] = None; sys.path.insert(0, sys.argv[1]); "
            "from c2c.latency import _time_in_child; _time_in_child()")
    job = {"repeats": 3, "programs": [{"entry": "policy", "source": HOVER, "args": [[{"bird": [[0, 400]]}]] * 5}]}
    import subprocess
    done = subprocess.run([sys.executable, "-c", code, str(latency.ROOT)], input=json.dumps(job),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    reply = json.loads(done.stdout)
    assert len(reply["per_state_ns"][0]) == 5 and all(ns > 0 for ns in reply["per_state_ns"][0])


def test_interpreter_speedups_compare_each_program_with_the_first_interpreter():
    def row(name, exe, median):
        return {"name": f"{name} [{exe}]", "source": "measured", "median_s": median,
                "python": {"executable": exe, "version": "3.x"}}
    rows = [row("a", "/one", 2.0), row("b", "/one", 9.0), row("a", "/two", 1.0), row("b", "/two", 3.0),
            {"name": "plain", "source": "measured", "median_s": 1.0}]
    got = latency.interpreter_speedups(rows)
    assert [(q["program"], q["python"], q["speedup"]) for q in got] == [("a", "/two", 2.0), ("b", "/two", 3.0)]


def test_rows_of_runs_of_one_game_have_their_own_names():
    """Three Flappy runs: three names, so each is compared with itself under another interpreter."""
    names = [latency.row_name({"game": "flappy", "run": f"/x/fixtures/runs/{run}/run.json"})
             for run in ("flappy", "flappy-2", "flappy-3")]
    assert names == ["flappy champion policy(state)", "flappy champion policy(state) (run flappy-2)",
                     "flappy champion policy(state) (run flappy-3)"]
    rows = [{"name": f"{n} [{py}]", "source": "measured", "median_s": m, "python": {"executable": py, "version": "3"}}
            for py, scale in (("/a", 1.0), ("/b", 0.5)) for n, m in zip(names, (1.0 * scale, 2.0 * scale, 3.0 * scale))]
    got = latency.interpreter_speedups(rows)
    assert [(q["program"], q["speedup"]) for q in got] == [(n, 2.0) for n in names]
