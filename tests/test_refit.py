"""Constants as parameters (hoisting rules, byte-exact write-back) and the two refit searches."""
from __future__ import annotations

import ast
import json
from pathlib import Path

import pytest

from c2c import program, refit, sandbox
from c2c.parallel import SerialExecutor

ROOT = Path(__file__).resolve().parents[1]
RUNS = [ROOT / "fixtures/runs/flappy/run.json", ROOT / "fixtures/runs/pong/run.json"]
SMALL_CAP = 3000           # a short cap keeps search tests fast; narrow still fails zero-shot


def flappy_champion() -> str:
    rec = json.loads(RUNS[0].read_text())
    return rec["programs"][rec["champion"]["program"]]["source"]


def recorded_programs():
    for path in RUNS:
        if not path.exists():
            continue
        for p in json.loads(path.read_text())["programs"]:
            if p.get("source"):
                yield pytest.param(p["source"], id=f"{path.parent.name}-{p['index']}")


# --- hoisting ---------------------------------------------------------------------------

def test_ints_and_floats_are_hoisted_bools_and_strings_are_not():
    c = refit.Constants("a = 3\nb = 0.5\nc = True\nd = 'x'\ne = None\nf = 1j\n")
    assert c.values == [3, 0.5]
    assert [type(v) for v in c.values] == [int, float]


def test_subscripts_slices_and_range_are_left_alone():
    src = ("def policy(s):\n"
           "    xs = s['pipe'][0]\n"
           "    ys = xs[1:3]\n"
           "    zs = xs[i + 7]\n"
           "    for i in range(4, 9, 2):\n"
           "        pass\n"
           "    return f(5)[2] * 6.5\n")
    c = refit.Constants(src)
    assert c.values == [5, 6.5]       # f(5) is the subscripted value, not its index


def test_one_parameter_per_distinct_value_and_negatives_by_magnitude():
    c = refit.Constants("a = 2.0\nb = -2.0\nc = 2\nd = -7\ne = 2.0 * a\n")
    assert c.values == [2.0, 7]
    first = c.parameters[0]
    assert [lit.text for lit in first.literals] == ["2.0", "2.0", "2", "2.0"]
    assert [lit.line for lit in first.literals] == [1, 2, 3, 5]
    # the minus stays in the source: only the magnitude is rewritten
    assert c.write([3.0, 7]) == "a = 3.0\nb = -3.0\nc = 3\nd = -7\ne = 3.0 * a\n"


def test_write_keeps_comments_layout_and_unchanged_token_text():
    src = "x = 1e3   # a comment: 5.0\ny = 0x10 + 1_000\nz = (  .5 )\n"
    c = refit.Constants(src)
    assert c.values == [1000.0, 16, 0.5]          # 1e3 and 1_000 are one value
    assert c.write(c.values) == src
    assert c.write([1000, 16, 0.25]) == "x = 1e3   # a comment: 5.0\ny = 0x10 + 1_000\nz = (  0.25 )\n"
    assert c.write([2000.0, 32, 0.5]) == "x = 2000.0   # a comment: 5.0\ny = 32 + 2000\nz = (  .5 )\n"


def test_byte_offsets_survive_non_ascii_text():
    src = "s = 'élan → ünïcode'; k = 4.5  # ça\nm = 'ø' * 2\n"
    c = refit.Constants(src)
    assert c.values == [4.5, 2]
    assert c.write([9.0, 3]) == "s = 'élan → ünïcode'; k = 9.0  # ça\nm = 'ø' * 3\n"


def test_negative_and_non_integral_values_are_written_safely():
    src = "def policy(s):\n    return 'flap' if 2.0 ** s['t'] - 3 > 0 else 'noop'\n"
    c = refit.Constants(src)
    assert c.values == [2.0, 3, 0]
    out = c.write([-2.0, 1.5, 0])
    assert "(-2.0) ** s['t'] - 1.5" in out          # parenthesised: -2.0 ** t would be -(2.0 ** t)
    tree = ast.parse(out)
    assert any(isinstance(n, ast.Constant) and n.value == 1.5 for n in ast.walk(tree))
    assert refit.Constants(out).values == [2.0, 1.5, 0]


@pytest.mark.parametrize("source", list(recorded_programs()))
def test_round_trip_is_byte_exact_on_every_recorded_program(source):
    c = refit.Constants(source)
    assert c.write(c.values) == source
    assert c.write([v * 1.0 for v in c.values]) == source   # equal values keep their token text


def test_a_refitted_program_is_an_ordinary_program():
    src = flappy_champion()
    c = refit.Constants(src)
    assert len(c) > 5
    new = c.write([v * 1.1 for v in c.values])
    assert new != src
    assert sandbox.trial(new) == new                # checks and loads like any other program
    assert refit.Constants(new).values == [refit._clean(v * 1.1) for v in c.values]


def test_candidates_follow_the_reference_multipliers():
    assert refit.candidates(2.0) == [0.5, 1.0, 1.5, 1.8, 2.2, 2.5, 3.0, 4.0, 8.0,
                                     -0.5, -1.0, -1.5, -1.8, -2.2, -2.5, -3.0, -4.0, -8.0]
    assert refit.candidates(0) == [0.1, -0.1, 0.5, 1.0, -1.0]   # 0 itself is not a change


# --- rollouts ----------------------------------------------------------------------------

def test_survival_matches_the_env_and_the_rollout_runner():
    from c2c.envs import make
    from c2c.rollout import play_episode
    src = flappy_champion()
    r = refit.survival(src, "narrow", SMALL_CAP)
    env = make("flappy", variant="narrow", max_ticks=SMALL_CAP)
    ep = sandbox.run(lambda: play_episode(program.load(src), env, seed=None, fallback="noop").to_dict()).value
    assert (r["ticks"], r["end"], r["error"]) == (ep["ticks"], ep["end"], None)
    assert r["ticks"] < SMALL_CAP and r["end"] == "pipe"


def test_a_looping_program_is_a_failure_with_evidence():
    src = "def policy(state):\n    while True:\n        pass\n"
    r = refit.survival(src, "heavy", SMALL_CAP, time_s=0.3)
    assert r["ticks"] == 0 and r["end"] == "timeout" and "time limit" in r["error"]


def test_a_rejected_program_scores_zero():
    r = refit.survival("import os\ndef policy(state):\n    return 'flap'\n", "heavy", SMALL_CAP)
    assert r["ticks"] == 0 and r["end"] == "rejected" and "import os" in r["error"]


def test_a_raising_policy_plays_the_fallback():
    r = refit.survival("def policy(state):\n    return 1 / 0\n", None, SMALL_CAP)
    assert r["error"] is None and r["fallbacks"] == r["ticks"] > 0


# --- the searches ------------------------------------------------------------------------

def test_coordinate_search_improves_a_failing_cell():
    src = flappy_champion()
    r = refit.coordinate(src, "narrow", executor=SerialExecutor(), cap=SMALL_CAP, budget=60_000)
    assert r.after > r.before
    assert r.moved and all(m["old"] != m["new"] for m in r.moved)
    assert r.env_steps >= r.before + r.after
    assert refit.survival(r.source, "narrow", SMALL_CAP)["ticks"] == r.after
    assert refit.Constants(r.source).write(refit.Constants(r.source).values) == r.source


def test_cma_improves_a_failing_cell_within_its_budget():
    src = flappy_champion()
    budget = 30_000
    r = refit.cma_es(src, "narrow", budget=budget, executor=SerialExecutor(), cap=SMALL_CAP)
    assert r.after > r.before
    assert refit.survival(r.source, "narrow", SMALL_CAP)["ticks"] == r.after
    # checked before every batch: at most one batch (a population of capped rollouts) over
    assert r.env_steps < budget + 20 * SMALL_CAP


def test_coordinate_search_takes_the_first_strictly_better_candidate():
    # survival grows with the first constant (flap only below a line); the first multiplier
    # that lives longer is x0.25 on a constant whose larger values would have been better.
    src = ("def policy(state):\n"
           "    return 'flap' if state['bird'][0][1] > 400.0 else 'noop'\n")
    r = refit.coordinate(src, None, executor=SerialExecutor(), cap=SMALL_CAP, passes=1)
    first = refit.candidates(400.0)
    scores = [refit.survival(src.replace("400.0", repr(v)), None, SMALL_CAP)["ticks"] for v in first]
    expected = next((v for v, s in zip(first, scores) if s > r.before), 400.0)
    assert r.values == [expected]


# --- objectives ---------------------------------------------------------------------------

class _CloseToSeven:
    """A custom objective that never runs the program: minus the first constant's distance to 7."""

    name, unit, target = "seven", "closeness", 0.0

    def __call__(self, source: str) -> dict:
        value = refit.Constants(source).values[0]
        return {"value": -abs(value - 7), "env_steps": 1, "end": None, "error": None}


def test_a_search_maximises_whatever_objective_it_is_given():
    r = refit.coordinate("GAIN = 2.0\n", _CloseToSeven(), executor=SerialExecutor())
    # first strictly better candidate, two passes: 2.0 -> 2.2 (x1.1), then 2.2 -> 2.42 (x1.1)
    assert r.values == [2.42] and r.before == -5.0 and r.after == pytest.approx(-4.58)
    assert r.summary().startswith("coordinate on seven: -5.0 -> -4.58") and r.unit == "closeness"
    cma = refit.cma_es("GAIN = 2.0\n", _CloseToSeven(), budget=400, executor=SerialExecutor())
    assert cma.after > cma.before and abs(cma.values[0] - 7) < 1


def test_a_flappy_variant_name_is_shorthand_for_survival():
    assert refit.objective_of("narrow", SMALL_CAP) == refit.Survival("narrow", SMALL_CAP)
    assert refit.objective_of(None) == refit.Survival(None, refit.MAX_TICKS)
    src = "def policy(state):\n    return 'flap' if state['bird'][0][1] > 400.0 else 'noop'\n"
    survival = refit.Survival("narrow", SMALL_CAP)(src)
    assert survival["value"] == survival["ticks"] == refit.survival(src, "narrow", SMALL_CAP)["ticks"]


def test_episode_score_is_the_score_of_the_discrete_runners_episode():
    from c2c.envs import make
    from c2c.rollout import play_contained
    src = "def policy(state):\n    return 'flap' if state['bird'][0][1] > 300.0 else 'noop'\n"
    objective = refit.EpisodeScore.of("flappy", {"max_ticks": 600})
    assert objective.name == "flappy max_ticks=600" and objective.unit == "points"
    got = objective(src)
    ep = play_contained(src, lambda: make("flappy", max_ticks=600), seed=42, fallback="noop",
                        limits=sandbox.Limits.for_cap(600))
    assert got["value"] == ep.score and got["env_steps"] == ep.ticks and got["error"] is None
    broken = objective("def policy(state):\n    while True:\n        pass\n")
    assert broken["value"] == float("-inf") and broken["error"]
    r = refit.coordinate(src, objective, executor=SerialExecutor(), passes=1)
    assert r.after >= r.before and r.unit == "points"
    assert objective(r.source)["value"] == r.after
