"""Feature maps fitted by ARS on real MuJoCo tasks, with small budgets and scripted replies."""
from __future__ import annotations

import argparse
import json

from pathlib import Path

import numpy as np
import pytest

from c2c import ars, continuous, parallel, prompts
from c2c.cli import continuous as continuous_cli
from c2c.continuous import run as continuous_run
from c2c.errors import EXIT_PENDING
from c2c.llm import LLM, CassetteStore, Response
from c2c.runs import RunRecord

ROOT = Path(__file__).resolve().parents[1]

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
    return [1.0, g("cart_x"), g("pole_angle"), g("cart_velocity"), g("pole_angular_velocity"),
            math.sin(0.1 * t) + 0.0 * calls]
"""
# The same map against the names c2c used before issue 13: every feature reads its default, 0.0.
OLD_NAMES = PENDULUM.replace('"cart_x"', '"slider"').replace('"pole_angle"', '"hinge"')
GET_DEFAULT = "def terms(state, t):\n    return [state.get('pole_velocity', [0.0])[0]] + [1.0] * 5\n"
GUARDED_IN = ("def terms(state, t):\n    x = state['pole_speed'][0] if 'pole_speed' in state else 0.0\n"
              "    return [x + state['cart_x'][0]] + [1.0] * 5\n")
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
    for style in prompts.CONTINUOUS_PROMPTS:
        prompt = continuous.build_prompt(TASK, transitions, continuous.Config(TASK, prompt=style))
        lines = [ln for ln in prompt.splitlines() if ln.startswith('{"state"')]
        assert len(lines) == 40
        shown = json.loads(lines[1])
        assert shown["state"]["pole_angle"] == round(transitions[6]["state"]["pole_angle"][0], 4)
        assert shown["action"] == [round(transitions[6]["action"][0], 4)]
        assert "exactly 14 floats" in prompt and "cart_velocity" in prompt and "__" not in prompt
    assert continuous.Config(TASK).prompt == "paper"
    with pytest.raises(ValueError, match="paper, informative"):
        continuous.Config(TASK, prompt="chatty")


def test_paper_prompt_carries_the_papers_information_and_no_more(transitions):
    """Reference-facts 3c, section by section."""
    prompt = continuous.build_prompt(TASK, transitions)
    assert prompt == continuous.build_prompt(TASK, transitions, continuous.Config(TASK, prompt="paper"))
    head, _, body = prompt.partition("Real transitions")
    # a library of candidate terms; the search fits a weight per term and zeroes useless ones
    assert "library of candidate control terms" in head and "one weight per term" in head
    assert "weights of unhelpful terms to zero" in head
    # the exact function shape with m = 14, each term weighted and summed into every actuator
    assert "def terms(state, t):" in head and "a list of 14 floats" in head and "state['cart_x'][0]" in head
    assert "multiplied by its own fitted weight" in head and "summed into every actuator" in head
    # advice on diverse mechanisms
    for mechanism in ("raw state fields", "velocities", "periodic function of t", "another frequency",
                      "phase offset", "products or differences", "constant bias", "saturates"):
        assert mechanism in head, mechanism
    # O(1), finite, guarded; only math; module-level state; one python block
    assert "order one" in head and "always finite" in head and "keys that may be missing" in head
    assert "`math` is the only module" in head and "module level" in head
    assert "Answer with one ```python block" in head
    # 40 real transitions (state, action, next, reward) as JSON lines rounded to 4 decimals, named
    lines = [json.loads(ln) for ln in body.splitlines() if ln.startswith('{"state"')]
    assert len(lines) == 40 and "rounded to 4 decimals" in body
    assert all(set(ln) == {"state", "action", "next", "reward"} for ln in lines)
    assert list(lines[0]["state"]) == list(transitions[0]["state"])       # the names reach the model here
    assert lines[0]["reward"] == round(transitions[0]["reward"], 4)
    # and no more: no mission, actuators, bounds, time step, episode cap, normalizer or clipping
    env = continuous.make_env(TASK)
    proto = env.protocol()
    env.close()
    assert proto["actuators"] == ["slide"] and "slide" not in prompt.lower()
    for absent in (continuous.MISSION, "Mission", "[-3, 3]", "-3.0", f"{proto['dt']:g}", "0.04",
                   str(proto["max_steps"]), "decisions", "standard deviation", "standardised", "normaliz",
                   "clipped", "actuator range", "random"):
        assert absent not in head, absent
    assert not any(word in prompt for word in ("Mission", "standardised", "actuator range"))


def test_informative_prompt_keeps_the_richer_information(transitions):
    prompt = continuous.build_prompt(TASK, transitions, continuous.Config(TASK, prompt="informative"))
    assert f"Mission: {continuous.MISSION}" in prompt and "slide" in prompt and "[-3, 3]" in prompt
    assert "0.04 s each" in prompt and "at most 1000 decisions" in prompt and "clipped" in prompt


def _expand(pattern: str) -> list[str]:
    """The names an omitted-block pattern stands for (see continuous.block_pattern)."""
    head, _, owners = pattern.partition(" for ")
    if "<body>" in head:
        width = int(owners.split(" and ")[0].removeprefix("i in 0.."))
        bodies = owners.split(" and <body> in ")[1].split(", ")
        return [head.replace("<body>", b).replace("<i>", str(i)) for b in bodies for i in range(width + 1)]
    return [head.replace("<name>", n) for n in owners.removeprefix("<name> in ").split(", ")]


@pytest.mark.parametrize("task", ["humanoid", "ant"])
def test_wide_observation_prompts_stay_bounded_and_name_what_they_leave_out(task):
    transitions = continuous.random_transitions(task, steps=12)
    names = list(transitions[0]["state"])
    cheetah_transitions = continuous.random_transitions("halfcheetah", steps=12)
    kept, omitted = continuous.shown_names(names)
    assert kept == names[:len(kept)] and sum(map(len, omitted.values())) == len(names) - len(kept)
    for prefix, block in omitted.items():
        assert _expand(continuous.block_pattern(prefix, block)) == block
    for style, factor in (("informative", 1.3), ("paper", 3.5)):
        config = continuous.Config(task, shown_every=1, prompt=style)
        prompt = continuous.build_prompt(task, transitions, config)
        cheetah = continuous.build_prompt("halfcheetah", cheetah_transitions,
                                          continuous.Config("halfcheetah", shown_every=1, prompt=style))
        assert len(prompt) < factor * len(cheetah), style
        for prefix, block in omitted.items():
            assert continuous.block_pattern(prefix, block) in prompt
            assert block[0] not in prompt
    humanoid = task == "humanoid"
    paper = continuous.build_prompt(task, transitions, continuous.Config(task, shown_every=1))
    assert f"show {len(kept)} of their {len(names)} fields" in paper
    assert json.loads(paper.splitlines()[-1])["state"] == {k: round(transitions[-1]["state"][k][0], 4) for k in kept}
    if humanoid:
        informative = continuous.build_prompt(task, transitions,
                                              continuous.Config(task, shown_every=1, prompt="informative"))
        assert "348 named values" in informative and "303 values are in state too" in informative
        assert "com_inertia_<body>_<i> for i in 0..9 and <body> in torso, lwaist" in informative
        assert ("actuator_force_<name> for <name> in abdomen_z_angular_velocity" in paper
                and "external_contact_force_<body>_<i> for i in 0..5" in paper)


@pytest.mark.parametrize("source, why", [
    (PENDULUM, None), (WRONG_LENGTH, "2 values, expected 6"), (NAN, "non-finite"),
    (RAISES, "KeyError"), (NO_LOAD, "import os"), (SYNTAX, "does not parse"), (HANGS, "TimeUp"),
    (OLD_NAMES, "does not have: 'slider', 'hinge'"), (GET_DEFAULT, "does not have: 'pole_velocity'"),
    (RAISES, "does not have: 'no_such_key'"), (GUARDED_IN, None)])
def test_check_map(transitions, source, why):
    from c2c import sandbox
    error = continuous.check_map(source, transitions, M, limits=sandbox.Limits(time_s=1.0, grace_s=1.0))
    if why is None:
        assert error is None
    else:
        assert error is not None and why in error


def test_a_map_reading_absent_names_is_told_the_valid_ones(transitions):
    error = continuous.check_map(OLD_NAMES, transitions, M)
    first, *rest = error.splitlines()
    assert first == ("the feature map reads names the observation does not have: 'slider', 'hinge' "
                     "(first on recorded state 0, t=0)")
    assert rest[-1] == "The state's 4 names are: cart_x, pole_angle, cart_velocity, pole_angular_velocity"
    raised = continuous.check_map(RAISES, transitions, M)
    assert "The map then failed: KeyError: 'no_such_key'" in raised


def test_failed_rollouts_end_with_evidence():
    rollout = ars.Rollout(np.zeros((1, M)), ars.Normalizer(M).frozen(), 100, True)
    r = continuous.play(TASK, (), LATE_RAISE, M, rollout)
    assert r.steps == 5 and "RuntimeError at tick 5: boom" in r.error and r.stats.n == 5
    r = continuous.play(TASK, (), LATE_HANG, M, rollout, time_limit_s=0.3)
    assert r.steps == 3 and r.error.startswith("TimeUp at tick 3")
    ok = continuous.play(TASK, (), PENDULUM, M, rollout)
    assert ok.error is None and ok.steps > 3 and ok.ret == ok.steps - 1     # v5: no reward on the fall


def test_a_map_that_does_not_load_is_a_failed_rollout_with_no_step():
    rollout = ars.Rollout(np.zeros((1, M)), ars.Normalizer(M).frozen(), 100, True)
    r = continuous.play(TASK, (), "def terms(s, t):\n    return [0.0] * 4\nraise RuntimeError('at load')\n", M,
                        rollout)
    assert r.steps == 0 and r.ret == 0.0 and r.stats.n == 0
    assert r.error == "ProgramError at tick 0: the program failed while loading: RuntimeError: at load"


def test_the_latency_decision_is_the_fits_decision():
    """c2c latency times the stored champion through the fit's own LinearPolicy and episode loop."""
    from c2c import latency
    from c2c.continuous.fitting import LinearPolicy, play_episode
    path = Path(__file__).resolve().parents[1] / "fixtures/runs/invertedpendulum/baseline.json"   # raw observation
    ch = latency.continuous_champion(path, states=7)
    assert len(ch["states"]) == 7 and all(isinstance(t, int) for _, t in ch["states"])
    env = continuous.make_env(ch["task"], ch["champion"].get("env_options"))
    ep = play_episode(env, LinearPolicy.of_champion(ch["champion"], None, env), 4000, keep_states=True)
    assert ep["error"] is None and len(ep["states"]) == ep["steps"]
    bad = LinearPolicy(lambda s, t: [1.0, float("nan")], 2, np.zeros((1, 2)), np.zeros(2), np.ones(2), -1.0, 1.0)
    with pytest.raises(ValueError, match="non-finite values at positions \\[1\\]"):
        bad({}, 0)


def test_the_action_bounds_are_held_as_float64_and_change_no_action():
    """gymnasium's float32 bounds are cast once; every action is bit for bit the one clipped by them."""
    from c2c.continuous.fitting import LinearPolicy
    rng = np.random.default_rng(3)
    low32, high32 = np.full(3, -0.4, dtype=np.float32), np.array([0.4, 1.0, 0.7], dtype=np.float32)
    W, shift, scale = rng.normal(size=(3, 5)), rng.normal(size=5), rng.uniform(0.5, 2.0, size=5)
    policy = LinearPolicy(None, 5, W, shift, scale, low32, high32)
    assert policy.low.dtype == policy.high.dtype == np.float64
    for _ in range(200):
        x = rng.normal(scale=3.0, size=5)
        expected = np.minimum(np.maximum(W @ ((x - shift) / scale), low32), high32)
        got = policy.act(x)
        assert got.dtype == expected.dtype == np.float64 and got.tobytes() == expected.tobytes()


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
    prompts_sent = [r.messages[0]["content"] for r in script.requests]
    assert len(set(prompts_sent)) == 4                                   # a fresh sample (and prompt) per map
    assert record["samples"] == [{"map": i, "env_seed": 900 + i, "action_seed": i, "steps": 240, "shared": False}
                                 for i in range(4)]
    assert record["protocol"]["prompt"] == "paper" and record["protocol"]["shared_sample"] is False
    assert record["protocol"]["mission"] is None and "Mission" not in prompts_sent[0]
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
    assert record.totals["env_steps"] == 4 * 240 + sum(f["total_env_steps"] for f in record["fits"])
    again = continuous.evaluate_champion(champion, champion["test"]["seeds"])
    assert again["returns"] == champion["test"]["returns"]                 # the stored champion replays
    baseline = json.loads((tmp_path / "run" / "baseline.json").read_text())
    assert baseline["features"] == "raw_observation" and np.array(baseline["W"]).shape == (1, 4)


def test_an_interrupted_run_continues_its_finished_fits_and_ends_as_an_unbroken_run(tmp_path, monkeypatch):
    replies = [fence(PENDULUM), fence(PENDULUM.replace("calls = 0", "calls = 0  # second")), "x", "y"]
    unbroken = continuous.Synthesis(_tiny_config(), LLM("record", CassetteStore(tmp_path / "c"), Script(replies)),
                                    tmp_path / "whole", progress=False, log=lambda s: None).run()
    fitted = []
    real_fit_map = continuous.fit_map

    def fit_then_stop(*args, **kw):
        if len(fitted) == 3:
            raise KeyboardInterrupt
        fitted.append(args[1])
        return real_fit_map(*args, **kw)

    monkeypatch.setattr(continuous_run, "fit_map", fit_then_stop)
    llm = LLM("replay", CassetteStore(tmp_path / "c"))
    with pytest.raises(KeyboardInterrupt):
        continuous.Synthesis(_tiny_config(), llm, tmp_path / "run", progress=False, log=lambda s: None).run()
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "interrupted"
    fitted.clear()
    monkeypatch.setattr(continuous_run, "fit_map", lambda *a, **kw: (fitted.append(a[1]), real_fit_map(*a, **kw))[1])
    lines = []
    again = continuous.Synthesis(_tiny_config(), llm, tmp_path / "run", progress=False, log=lines.append).run()
    assert len(fitted) == 3 and again["meta"]["fits_continued"] == 3       # 2 maps + 1 refit kept, 3 fits left
    assert sum("continued from the unfinished run" in line for line in lines) == 3
    assert again["status"] == "complete" and again["sessions"] == 2
    for a, b in zip(unbroken["fits"], again["fits"], strict=True):
        assert (a["purpose"], a["map"], a["ars_seed"], a["W"]) == (b["purpose"], b["map"], b["ars_seed"], b["W"])
        assert a["validation"] == b["validation"] and a["test"] == b["test"]
    assert again["champion"] == unbroken["champion"] and again.totals["env_steps"] == unbroken.totals["env_steps"]
    a, b = (json.loads((tmp_path / d / "champion.json").read_text()) for d in ("whole", "run"))
    assert a["W"] == b["W"] and a["normalizer"] == b["normalizer"] and a["test"] == b["test"]


def test_each_map_gets_its_own_sample_or_one_shared_sample():
    fresh = continuous.map_samples(continuous.Config(TASK, maps=3))
    assert [(s["env_seed"], s["action_seed"]) for s in fresh] == [(900, 0), (901, 1), (902, 2)]
    assert [s["env_steps"] for s in fresh] == [240] * 3 and len({s["prompt"] for s in fresh}) == 3
    assert fresh[1]["transitions"] == continuous.random_transitions(TASK, 240, 901, 1)
    assert fresh[0]["transitions"][0]["state"] != fresh[1]["transitions"][0]["state"]
    shared = continuous.map_samples(continuous.Config(TASK, maps=3, shared_sample=True))
    assert [(s["env_seed"], s["action_seed"]) for s in shared] == [(900, 0)] * 3
    assert [s["env_steps"] for s in shared] == [240, 0, 0] and len({s["prompt"] for s in shared}) == 1
    assert shared[0]["prompt"] == fresh[0]["prompt"]                       # map 0 sees the same sample either way


def test_each_map_is_checked_on_its_own_sample(tmp_path):
    """A map that fails only on map 0's first state is rejected as map 0 and accepted as map 1."""
    samples = continuous.map_samples(continuous.Config(TASK, maps=2, terms=M))
    x0 = samples[0]["transitions"][0]["state"]["cart_x"][0]
    picky = ("def terms(state, t):\n"
             f"    if state['cart_x'][0] == {x0!r}:\n        raise ValueError('map 0 sample')\n"
             "    return [1.0] * 6\n")
    assert all(tr["state"]["cart_x"][0] != x0 for tr in samples[1]["transitions"])
    script = Script([fence(picky), fence(picky)])
    config = continuous.Config(TASK, maps=2, terms=M)
    record = RunRecord.create(tmp_path / "run.json", kind="continuous", protocol=config.to_dict())
    synthesis = continuous.Synthesis(config, LLM("record", CassetteStore(tmp_path / "c"), script), tmp_path,
                                     progress=False, log=lambda s: None)
    maps = synthesis.synthesize(record, samples)
    assert "map 0 sample" in maps[0]["error"] and maps[1]["error"] is None
    assert [(mp["env_seed"], mp["action_seed"]) for mp in maps] == [(900, 0), (901, 1)]
    assert [r.messages[0]["content"] for r in script.requests] == [s["prompt"] for s in samples]


def _replay_recorded_prompts(run: Path):
    """Rebuild every map's prompt of a recorded run from its protocol and replay it from the
    shipped cassettes: the request (so the cassette key) and the checked map must be the recorded ones."""
    rec = RunRecord.load(run)
    config = continuous.Config.from_protocol(rec["protocol"])
    samples = continuous.map_samples(config)
    synthesis = continuous.Synthesis(config, LLM("replay"), run.parent / "unused", progress=False)
    for exchange, program in zip(rec["exchanges"], rec.programs):
        index = int(exchange["purpose"].removeprefix("feature map "))
        cassette = synthesis.llm.complete(synthesis.request(samples[index]["prompt"], index))
        assert cassette.key == exchange["key"]
        source, error = continuous.map_from_reply(cassette.response.text, samples[index]["transitions"],
                                                  config.terms)
        assert (source, error) == (program["source"], program["error"]), f"map {index}"
    return rec, config


def test_halfcheetah_informative_run_replays_its_prompts_from_the_cassettes():
    rec, config = _replay_recorded_prompts(ROOT / "fixtures" / "runs" / "halfcheetah-informative")
    assert "prompt" not in rec["protocol"] and "shared_sample" not in rec["protocol"]     # recorded before both
    assert (config.prompt, config.shared_sample) == ("informative", True)
    assert len(rec["exchanges"]) == 6


def _paper_runs() -> list[Path]:
    out = []
    for path in sorted((ROOT / "fixtures" / "runs").glob("*/run.json")):
        rec = RunRecord.load(path)
        if rec["kind"] == "continuous" and rec["protocol"].get("prompt") == "paper":
            out.append(path.parent)
    return out


@pytest.mark.parametrize("run", _paper_runs(), ids=lambda p: p.name)
def test_every_paper_prompt_run_replays_its_prompts_and_is_complete(run):
    rec, config = _replay_recorded_prompts(run)
    assert (config.prompt, config.shared_sample) == ("paper", False)      # the paper's prompt, a sample per map
    assert len(rec["exchanges"]) == 6 and rec["status"] == "complete"
    assert run.name == config.task and rec["champion"] is not None and rec["baseline"] is not None
    purposes = [f["purpose"] for f in rec["fits"]]
    usable = sum(p["error"] is None for p in rec.programs)
    assert purposes == ["fit"] * usable + ["refit"] * 3 + ["baseline"] * 3
    assert all(f["episodes"] >= config.ars.iterations * config.ars.directions * 2 for f in rec["fits"])


def test_the_recorded_tasks_include_the_pendulum_and_reacher():
    assert {"invertedpendulum", "reacher", "inverteddoublependulum"} <= {p.name for p in _paper_runs()}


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
    pending = continuous_cli.run_fit_cli(_cli(continuous_cli.add_fit_arguments, argv + ["--llm", "manual",
                                                                          "--out", str(tmp_path / "a")]))
    assert pending == EXIT_PENDING and "2 feature-map prompt(s)" in capsys.readouterr().err
    from c2c.llm import answer_pending
    store = CassetteStore(tmp_path / "cassettes")
    for key in store.pending_keys():
        answer_pending(store, key, padded[store.pending_request(key).sample], answered_by="tests (scripted reply)")
    assert continuous_cli.run_fit_cli(_cli(continuous_cli.add_fit_arguments,
                                       argv + ["--llm", "replay", "--out", str(tmp_path / "b")])) == 0
    out = capsys.readouterr().out
    assert "champion: map 0" in out and "non-finite" in out
    assert continuous_cli.run_eval_cli(_cli(continuous_cli.add_eval_arguments,
                                        [str(tmp_path / "b"), "--seeds", "4000", "4001", "--executor", "serial"])) == 0
    table = capsys.readouterr().out
    champion = continuous.load_champion(tmp_path / "b" / "champion.json")
    assert f"{champion['test']['returns'][0]:.2f}" in table and "median return" in table


def test_fit_flags_choose_the_prompt_the_sample_and_the_env_version(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("C2C_CASSETTES", str(tmp_path / "cassettes"))
    base = [TASK, "--maps", "2", "--executor", "serial", "--quiet", "--llm", "manual"]
    args = _cli(continuous_cli.add_fit_arguments, base)
    assert (args.prompt, args.shared_sample, args.env_version) == ("paper", False, "v5")
    argv = base + ["--prompt", "informative", "--shared-sample", "--env-version", "v4", "--out", str(tmp_path / "a")]
    assert continuous_cli.run_fit_cli(_cli(continuous_cli.add_fit_arguments, argv)) == EXIT_PENDING
    capsys.readouterr()
    protocol = json.loads((tmp_path / "a" / "run.json").read_text())["protocol"]
    assert (protocol["prompt"], protocol["shared_sample"]) == ("informative", True)
    assert protocol["env_options"] == {"version": "v4"} and protocol["env"]["gym_id"] == "InvertedPendulum-v4"
    store = CassetteStore(tmp_path / "cassettes")
    sent = {store.pending_request(k).messages[0]["content"] for k in store.pending_keys()}
    assert len(sent) == 1 and "Mission:" in sent.pop()


def _champion(tmp_path, name="champion.json", **changes):
    champion = {"format": continuous.CHAMPION_FORMAT, "task": TASK, "env_options": {}, "features": "feature_map",
                "source": PENDULUM, "terms": M, "W": [[0.0] * M], "normalizer": ars.Normalizer(M).to_dict(),
                "test": None, **changes}
    path = tmp_path / name
    path.write_text(json.dumps(champion))
    return path


@pytest.mark.parametrize("changes, why", [
    ({"format": "something-else"}, "is not a stored continuous champion"),
    ({"task": "cartpole"}, "unknown task 'cartpole'"),
    ({"W": [[0.0] * M] * 2}, "W has shape (2, 6), but invertedpendulum (v5) has 1 action(s)"),
    ({"W": [[0.0] * 5]}, "W must be 1 x 6"),
    ({"terms": 0}, "term count"),
    ({"source": None}, "needs its map's source"),
    ({"features": "raw_observation", "source": None, "terms": None}, "the 4 values of the raw observation"),
    ({"normalizer": ars.Normalizer(5).to_dict()}, "normalizer's mean has length 5, but W has 6 columns"),
    ({"env_options": {"version": "v3"}}, "version must be one of"),
    ({"env_options": {"gravity": 1}}, "has no v5 option(s) gravity"),
])
def test_eval_fit_refuses_a_broken_champion_with_exit_2(tmp_path, capsys, changes, why):
    path = _champion(tmp_path, **changes)
    with pytest.raises(ValueError) as error:
        continuous.load_champion(path)
    assert why in str(error.value)
    from c2c import cli
    assert cli.main(["eval-fit", str(path), "--executor", "serial"]) == 2
    err = capsys.readouterr().err
    assert why in err and len(err.strip().splitlines()) == 1
    (tmp_path / "bad.json").write_text("{not json")
    assert cli.main(["eval-fit", str(tmp_path / "bad.json")]) == 2
    assert "not valid JSON" in capsys.readouterr().err


def test_a_valid_champion_loads_and_the_env_version_can_be_replaced(tmp_path):
    champion = continuous.load_champion(_champion(tmp_path))
    assert champion["env_options"] == {}
    raw = _champion(tmp_path, "raw.json", features="raw_observation", source=None, terms=None, W=[[0.0] * 4],
                    normalizer=ars.Normalizer(4).to_dict())
    assert continuous.load_champion(raw, env_version="v4")["env_options"] == {"version": "v4"}
    wide = _champion(tmp_path, "wide.json", task="inverteddoublependulum", features="raw_observation", source=None,
                     terms=None, W=[[0.0] * 9], normalizer=ars.Normalizer(9).to_dict())
    assert continuous.load_champion(wide)["W"] == [[0.0] * 9]
    with pytest.raises(ValueError, match=r"inverteddoublependulum \(v4\) has 1 action\(s\).*11 values"):
        continuous.load_champion(wide, env_version="v4")          # v4 observes 11 values, v5 9
    for stored in (ROOT / "fixtures" / "runs").glob("*/champion.json"):
        continuous.load_champion(stored)                              # the shipped champions pass
    for stored in (ROOT / "fixtures" / "runs").glob("*/baseline.json"):
        continuous.load_champion(stored)


def test_eval_fit_never_scores_a_champion_whose_episodes_all_fail(tmp_path, capsys):
    fails = "def terms(state, t):\n    if t >= 2:\n        raise RuntimeError('boom')\n    return [0.0] * 6\n"
    path = _champion(tmp_path, source=fails)
    argv = [str(path), "--seeds", "4000", "4001", "--executor", "serial"]
    assert continuous_cli.run_eval_cli(_cli(continuous_cli.add_eval_arguments, argv)) == 1
    out = capsys.readouterr()
    assert "median return 0.00" not in out.out and not any(ln.startswith("median") for ln in out.out.splitlines())
    assert "every episode failed (2 of 2): no median return" in out.out and "RuntimeError at tick 2: boom" in out.out
    assert "2 of 2 episodes failed" in out.err
    ok = _champion(tmp_path, "ok.json")
    assert continuous_cli.run_eval_cli(_cli(continuous_cli.add_eval_arguments, [str(ok), "--seeds", "4000",
                                                                         "--executor", "serial"])) == 0
    assert "median return" in capsys.readouterr().out


def test_eval_fit_refuses_a_champion_that_reads_absent_names(tmp_path, capsys):
    path = _champion(tmp_path, source=OLD_NAMES)          # fitted before the names were the paper's
    assert continuous.load_champion(path)["source"] == OLD_NAMES
    code = continuous_cli.run_eval_cli(_cli(continuous_cli.add_eval_arguments, [str(path), "--executor", "serial"]))
    err = capsys.readouterr().err
    assert code == 2 and "does not have: 'slider', 'hinge'" in err and "cart_x, pole_angle" in err


def test_terms_are_checked_finite_even_where_a_cheap_check_overflows():
    from c2c.continuous.checks import _as_terms
    assert list(_as_terms([1e200, -1e200, 1.0], 3)) == [1e200, -1e200, 1.0]     # x . x overflows: still finite
    assert _as_terms([1.0, float("nan"), float("-inf")], 3) == "terms returned non-finite values at positions [1, 2]"
    assert _as_terms([[1.0, 2.0]], 2).startswith("terms returned list (shape (1, 2))")
