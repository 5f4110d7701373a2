"""Feature maps fitted by ARS on real MuJoCo tasks, with small budgets and scripted replies."""
from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from c2c import ars, continuous, parallel
from c2c.llm import LLM, CassetteStore, Response

# A hand-written InvertedPendulum map (not an LLM reply). Its module-level counter makes the
# map stateful: results must not depend on which worker played which episodes before.
PENDULUM = """import math
calls = 0

def terms(state, t):
    global calls
    calls += 1
    def g(k):
        try:
            return float(state[k][0])
        except Exception:
            return 0.0
    return [1.0, g("slider"), g("hinge"), g("slider_velocity"), g("hinge_angular_velocity"),
            math.sin(0.1 * t) + 0.0 * calls]
"""
M = 6
WRONG_LENGTH = "def terms(state, t):\n    return [1.0, 2.0]\n"
NAN = "def terms(state, t):\n    return [float('nan')] + [0.0] * 5\n"
RAISES = "def terms(state, t):\n    return [state['no_such_key'][0]] * 6\n"
NO_LOAD = "import os\ndef terms(state, t):\n    return [0.0] * 6\n"
SYNTAX = "def terms(state, t)\n    return [0.0] * 6\n"
HANGS = "def terms(state, t):\n    while True:\n        pass\n"
LATE_RAISE = "def terms(state, t):\n    if t == 5:\n        raise RuntimeError('boom')\n    return [0.0] * 6\n"
LATE_HANG = "def terms(state, t):\n    while t == 3:\n        pass\n    return [0.0] * 6\n"
TASK = "invertedpendulum"


def fence(source: str) -> str:
    return f"Here are the terms.\n\n```python\n{source}```\n"


@pytest.fixture(scope="module")
def transitions():
    return continuous.random_transitions(TASK)


def test_random_transitions_and_prompt(transitions):
    env = continuous.make_env(TASK)
    first, _ = env.reset(seed=continuous.RANDOM_ENV_SEED)
    assert len(transitions) == 240 and transitions[0]["state"] == first
    assert transitions == continuous.random_transitions(TASK)             # deterministic
    assert any(tr["t"] == 0 for tr in transitions[1:])                     # pendulums fall: resets
    prompt = continuous.build_prompt(TASK, transitions)
    lines = [ln for ln in prompt.splitlines() if ln.startswith('{"state"')]
    assert len(lines) == 40
    shown = json.loads(lines[1])
    assert shown["state"]["hinge"] == round(transitions[6]["state"]["hinge"][0], 4)
    assert shown["action"] == [round(transitions[6]["action"][0], 4)]
    assert "exactly 14 floats" in prompt and "slider_velocity" in prompt and "__" not in prompt


def test_wide_observation_prompt_stays_bounded():
    transitions = continuous.random_transitions("humanoid", steps=12)
    prompt = continuous.build_prompt("humanoid", transitions, continuous.Config("humanoid", shown_every=1))
    cheetah = continuous.build_prompt("halfcheetah", continuous.random_transitions("halfcheetah", steps=12),
                                      continuous.Config("halfcheetah", shown_every=1))
    assert "348 named values" in prompt and "303 values are in state too" in prompt
    assert "torso_inertia_xx" not in prompt and "inertia_xx" in prompt
    assert len(prompt) < 1.3 * len(cheetah)


@pytest.mark.parametrize("source, why", [
    (PENDULUM, None), (WRONG_LENGTH, "2 values, expected 6"), (NAN, "non-finite"),
    (RAISES, "KeyError"), (NO_LOAD, "import os"), (SYNTAX, "does not parse"), (HANGS, "TimeUp")])
def test_check_map(transitions, source, why):
    from c2c import sandbox
    error = continuous.check_map(source, transitions, M, limits=sandbox.Limits(time_s=1.0, grace_s=1.0))
    if why is None:
        assert error is None
    else:
        assert error is not None and why in error


def test_failed_rollouts_end_with_evidence():
    rollout = ars.Rollout(np.zeros((1, M)), ars.Normalizer(M).frozen(), 100, True)
    r = continuous.play(TASK, (), LATE_RAISE, M, rollout)
    assert r.steps == 5 and "RuntimeError at tick 5: boom" in r.error and r.stats.n == 5
    r = continuous.play(TASK, (), LATE_HANG, M, rollout, time_limit_s=0.3)
    assert r.steps == 3 and r.error.startswith("TimeUp at tick 3")
    ok = continuous.play(TASK, (), PENDULUM, M, rollout)
    assert ok.error is None and ok.steps > 3 and ok.ret == ok.steps - 1     # v5: no reward on the fall


def _small_fit(executor):
    return continuous.fit_map(TASK, PENDULUM, ars.ARSConfig(iterations=4, probe_every=2), executor, m=M,
                              progress=False)


def test_fitted_w_identical_across_executors_and_worker_counts():
    serial = _small_fit(parallel.SerialExecutor())
    for workers in (2, 3):
        with parallel.make_executor("process", workers) as ex:
            pooled = _small_fit(ex)
        assert np.array_equal(serial.W, pooled.W)
        assert serial.normalizer.to_dict() == pooled.normalizer.to_dict()
        assert serial.curve == pooled.curve


def test_fitted_w_identical_on_ray():
    pytest.importorskip("ray")
    import ray
    serial = _small_fit(parallel.SerialExecutor())
    try:
        ex = parallel.make_executor("ray", 2)
        assert np.array_equal(serial.W, _small_fit(ex).W)
    finally:
        ray.shutdown()


def test_small_fit_solves_inverted_pendulum():
    with parallel.make_executor("process", 2) as ex:
        fit = continuous.fit_map(TASK, PENDULUM, ars.ARSConfig(iterations=10, probe_every=5), ex, m=M,
                                 progress=False)
        test = continuous.evaluate(TASK, PENDULUM, fit.W, fit.normalizer, continuous.TEST_SEEDS, ex, m=M)
    assert test["returns"] == [1000.0] * 10 and test["steps"] == [1000] * 10
    assert fit.W.shape == (1, M) and fit.best_probe == 1000.0


class Script:
    """A scripted backend: reply i answers the i-th request (in sample order)."""

    name = "anthropic"

    def __init__(self, replies):
        self.replies, self.requests = list(replies), []

    def __call__(self, request):
        self.requests.append(request)
        text = self.replies[request.sample]
        return Response(text, "end_turn", {"input_tokens": 100, "output_tokens": 50}, request.model), 0.0


def _tiny_config(**kw):
    return continuous.Config(TASK, maps=4, terms=M, ars=ars.ARSConfig(iterations=2, probe_every=1),
                             refit_seeds=(1, 2), validation_seeds=(3000, 3001), test_seeds=(4000, 4001), **kw)


def test_run_records_maps_fits_and_champion(tmp_path):
    script = Script([fence(PENDULUM), fence(WRONG_LENGTH), "no code here", fence(RAISES)])
    llm = LLM("record", CassetteStore(tmp_path / "cassettes"), script)
    record = continuous.Synthesis(_tiny_config(), llm, tmp_path / "run", progress=False, log=lambda s: None).run()
    assert [r.sample for r in script.requests] == [0, 1, 2, 3]
    assert len({r.messages[0]["content"] for r in script.requests}) == 1   # same prompt, sample differs
    assert script.requests[0].model == "claude-opus-4-8" and script.requests[0].max_tokens == 4000
    programs = record.programs
    assert programs[0]["error"] is None and "calls = 0" in programs[0]["source"]
    assert "2 values" in programs[1]["error"] and "no ```python" in programs[2]["error"]
    assert "KeyError" in programs[3]["error"]
    purposes = [f["purpose"] for f in record["fits"]]
    assert purposes == ["fit", "refit", "refit", "baseline", "baseline"]
    assert all(len(f["curve"]) == 2 for f in record["fits"])
    assert record["protocol"]["ars"]["step"] == 0.02 and record["protocol"]["random_env_seed"] == 900
    assert record["champion"]["map"] == 0 and record["status"] == "complete"
    champion = continuous.load_champion(tmp_path / "run")
    assert champion["source"] == programs[0]["source"] and len(champion["test"]["returns"]) == 2
    assert record.totals["env_steps"] == 240 + sum(f["total_env_steps"] for f in record["fits"])
    again = continuous.evaluate_champion(champion, champion["test"]["seeds"])
    assert again["returns"] == champion["test"]["returns"]                 # the stored champion replays
    baseline = json.loads((tmp_path / "run" / "baseline.json").read_text())
    assert baseline["features"] == "raw_observation" and np.array(baseline["W"]).shape == (1, 4)


def test_manual_mode_writes_every_prompt_then_stops(tmp_path):
    store = CassetteStore(tmp_path / "cassettes")
    with pytest.raises(continuous.PendingMaps) as stop:
        continuous.Synthesis(_tiny_config(), LLM("manual", store), tmp_path / "run", progress=False).run()
    assert len(stop.value.pending) == 4 and len(store.pending_keys()) == 4
    assert "4 feature-map prompt(s)" in str(stop.value)
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "pending"


def _cli(add, argv):
    p = argparse.ArgumentParser()
    add(p)
    return p.parse_args(argv)


def test_fit_and_eval_commands_replay_from_cassettes(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("C2C_CASSETTES", str(tmp_path / "cassettes"))
    replies = [fence(PENDULUM), fence(NAN)]
    argv = [TASK, "--maps", "2", "--budget", "32", "--executor", "serial", "--quiet", "--no-baseline"]
    # the CLI's maps have 14 terms: pad the pendulum map
    padded = [r.replace("math.sin(0.1 * t) + 0.0 * calls]", "math.sin(0.1 * t) + 0.0 * calls] + [0.0] * 8")
              .replace("[0.0] * 5", "[0.0] * 13") for r in replies]
    pending = continuous.run_fit_cli(_cli(continuous.add_fit_arguments, argv + ["--llm", "manual",
                                                                          "--out", str(tmp_path / "a")]))
    assert pending == continuous.EXIT_PENDING and "2 feature-map prompt(s)" in capsys.readouterr().err
    from c2c.llm import answer_pending
    store = CassetteStore(tmp_path / "cassettes")
    for key in store.pending_keys():
        answer_pending(store, key, padded[store.pending_request(key).sample])
    assert continuous.run_fit_cli(_cli(continuous.add_fit_arguments,
                                       argv + ["--llm", "replay", "--out", str(tmp_path / "b")])) == 0
    out = capsys.readouterr().out
    assert "champion: map 0" in out and "non-finite" in out
    assert continuous.run_eval_cli(_cli(continuous.add_eval_arguments,
                                        [str(tmp_path / "b"), "--seeds", "4000", "4001", "--executor", "serial"])) == 0
    table = capsys.readouterr().out
    champion = continuous.load_champion(tmp_path / "b" / "champion.json")
    assert f"{champion['test']['returns'][0]:.2f}" in table and "median return" in table
