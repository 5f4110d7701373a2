"""Continuous control: the LLM writes a feature map, Augmented Random Search fits its weights.

The method of the paper's MuJoCo section (reference-facts section 3), in order:

1. ``random_transitions``: drive the task with uniform random actions and keep
   the transitions; every 6th goes into the prompt.
2. ``synthesize``: ask for L independent feature maps ``terms(state, t)`` of m
   terms (the same prompt, sample index 0..L-1). A map that fails to load, or
   does not return m finite floats on the recorded states, is kept with its
   error and skipped.
3. ``fit_map``: fit ``W`` of ``a = clip(W @ normalize(phi(o, t)), low, high)``
   by ARS (:mod:`c2c.ars`), its rollouts played through :mod:`c2c.parallel`.
4. select the map whose fit scores best on the VALIDATION seeds, refit it with
   fresh ARS seeds, and report the median refit on the held-out TEST seeds.
   (The reference selected on its test seeds; c2c does not.)
5. the baseline a user would pick instead: the same ARS on the raw normalized
   observation (Mania et al.), same budget and seeds.

Every constant of the protocol is a :class:`Config` field (ARS's in
:class:`c2c.ars.ARSConfig`) and lands in the run record.
"""
from __future__ import annotations

import dataclasses
import json
import math
import signal
import statistics
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from c2c import ars, parallel, program, prompts, sandbox
from c2c.envs.mujoco import CFRC_EXT_PARTS, CINERT_PARTS, CVEL_PARTS
from c2c.llm import LLM, PendingAnswer, Request
from c2c.runs import RunRecord

DEFAULT_MODEL = "claude-opus-4-8"        # the paper's model for MuJoCo
MAPS = 6                                 # L: independent feature maps per task
TERMS = 14                               # m: terms per map
MAX_TOKENS = 4000
RANDOM_STEPS = 240
RANDOM_ENV_SEED = 900
RANDOM_ACTION_SEED = 0
SHOWN_EVERY = 6                          # 240 / 6 = 40 transitions in the prompt
DECIMALS = 4
FULL_STATE_MAX = 60                      # wider observations show only joint positions and velocities
VALIDATION_SEEDS = tuple(range(3000, 3010))
TEST_SEEDS = tuple(range(4000, 4010))
FIT_SEED = 0                             # ARS direction seed of each map's first fit
REFIT_SEEDS = (1, 2, 3)                  # the selected map's refits (and the baseline's fits)
ROLLOUT_TIME_S = 60.0                    # one episode; beyond it the rollout fails with TimeUp
VALIDATE_TIME_S = 20.0                   # loading a map and running it on the recorded states
MISSION = "Earn the highest episode return you can."
CHAMPION_FORMAT = "c2c-continuous-champion-1"
RAW = None                               # the feature "map" of the baseline: the raw observation

# Observation blocks left out of the prompt for wide observations, by name suffix.
BLOCKS = {"inertia (cinert)": CINERT_PARTS, "centre-of-mass velocity (cvel)": CVEL_PARTS,
          "external contact force (cfrc_ext)": CFRC_EXT_PARTS, "actuator force (qfrc_actuator)": ("actuator_force",)}


@dataclass
class Config:
    """Everything that decides a continuous run; stored in the run record as its protocol."""

    task: str
    maps: int = MAPS
    terms: int = TERMS
    model: str = DEFAULT_MODEL
    max_tokens: int = MAX_TOKENS
    random_steps: int = RANDOM_STEPS
    random_env_seed: int = RANDOM_ENV_SEED
    random_action_seed: int = RANDOM_ACTION_SEED
    shown_every: int = SHOWN_EVERY
    decimals: int = DECIMALS
    full_state_max: int = FULL_STATE_MAX
    validation_seeds: tuple[int, ...] = VALIDATION_SEEDS
    test_seeds: tuple[int, ...] = TEST_SEEDS
    fit_seed: int = FIT_SEED
    refit_seeds: tuple[int, ...] = REFIT_SEEDS
    baseline: bool = True
    rollout_time_s: float = ROLLOUT_TIME_S
    ars: ars.ARSConfig = field(default_factory=ars.ARSConfig)
    env_options: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["ars"] = self.ars.to_dict()
        for k in ("validation_seeds", "test_seeds", "refit_seeds"):
            d[k] = list(d[k])
        return d


def make_env(task: str, env_options: dict | None = None):
    from c2c.envs.mujoco import MujocoTask
    return MujocoTask(task, **(env_options or {}))


# ----------------------------------------------------------------------------- 1. random transitions


def random_transitions(task: str, steps: int = RANDOM_STEPS, env_seed: int = RANDOM_ENV_SEED,
                       action_seed: int = RANDOM_ACTION_SEED, env_options: dict | None = None) -> list[dict]:
    """``steps`` transitions under uniform random actions; an ended episode resets (unseeded)."""
    env = make_env(task, env_options)
    rng = np.random.default_rng(action_seed)
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    state, _ = env.reset(seed=env_seed)
    t, out = 0, []
    for _ in range(steps):
        action = rng.uniform(low, high)
        after, reward, terminated, truncated, _ = env.step(action)
        out.append({"t": t, "state": state, "action": action.tolist(), "next": after, "reward": reward})
        state, t = after, t + 1
        if terminated or truncated:
            state, _ = env.reset()
            t = 0
    env.close()
    return out


def shown_names(names: Sequence[str], full_state_max: int = FULL_STATE_MAX) -> tuple[list[str], dict]:
    """The names shown in transition lines, and the omitted blocks (title -> names)."""
    if len(names) <= full_state_max:
        return list(names), {}
    omitted: dict[str, list[str]] = {}
    kept = []
    for name in names:
        title = next((t for t, parts in BLOCKS.items() if any(name.endswith("_" + p) for p in parts)), None)
        if title is None:
            kept.append(name)
        else:
            omitted.setdefault(title, []).append(name)
    return kept, omitted


def _rounded(values: dict | list, keep: Sequence[str] | None, decimals: int, as_list: bool = False):
    if isinstance(values, dict):
        names = keep if keep is not None else list(values)
        if as_list:
            return [round(float(values[k][0]), decimals) for k in names]
        return {k: round(float(values[k][0]), decimals) for k in names}
    return [round(float(v), decimals) for v in values]


def transition_lines(transitions: list[dict], keep: Sequence[str], every: int = SHOWN_EVERY,
                     decimals: int = DECIMALS, as_list: bool = False) -> list[str]:
    """Every ``every``-th transition as a JSON line {state, action, next, reward}.

    ``as_list`` writes states as lists in the order of ``keep`` (for wide observations,
    where repeating every name on every line would dominate the prompt).
    """
    return [json.dumps({"state": _rounded(tr["state"], keep, decimals, as_list),
                        "action": _rounded(tr["action"], None, decimals),
                        "next": _rounded(tr["next"], keep, decimals, as_list),
                        "reward": round(float(tr["reward"]), decimals)})
            for tr in transitions[::every]]


def _omitted_text(omitted: dict, total: int, kept: int) -> str:
    if not omitted:
        return ""
    lines = [f"- the observation is wide: the names above and the transition lines below cover only its {kept} "
             f"joint positions and velocities; its other {total - kept} values are in state too, but left out "
             "here to keep this prompt short. They are these per-body blocks:"]
    for title, names in omitted.items():
        parts = [p for p in next(ps for t, ps in BLOCKS.items() if t == title)]
        owners = []
        for name in names:
            owner = next(name[:-len(p) - 1] for p in parts if name.endswith("_" + p))
            if owner not in owners:
                owners.append(owner)
        lines.append(f"  {title}: <name>_{{{', '.join(parts)}}} for <name> in {', '.join(owners)}")
    return "\n".join(lines) + "\n"


def build_prompt(task: str, transitions: list[dict], config: Config | None = None) -> str:
    c = config or Config(task)
    env = make_env(task, c.env_options)
    names = list(env.names)
    proto = env.protocol()
    low, high = env.action_space.low, env.action_space.high
    env.close()
    kept, omitted = shown_names(names, c.full_state_max)
    bounds = sorted({(float(a), float(b)) for a, b in zip(low, high)})
    bounds_text = ", ".join(f"[{a:g}, {b:g}]" for a, b in bounds)
    actions = (f"a list of {len(proto['actuators'])} floats in {bounds_text}, one per actuator, in order: "
               f"{', '.join(proto['actuators'])}")
    lines = transition_lines(transitions, kept, c.shown_every, c.decimals, as_list=bool(omitted))
    fill = {
        "__M__": str(c.terms), "__MISSION__": MISSION, "__COUNT__": str(len(names)), "__FIRST__": names[0],
        "__NAMES__": ", ".join(kept), "__OMITTED__": _omitted_text(omitted, len(names), len(kept)),
        "__ACTIONS__": actions, "__CAP__": str(proto["max_steps"]), "__DT__": f"{proto['dt']:g}",
        "__SHOWN_NOTE__": (f" ({len(lines)} of {len(transitions)}, every {c.shown_every}th; an episode that "
                           "ended was reset)" + ("; each state is a list of the values of the names above, "
                                                 "in their order" if omitted else "")),
        "__TRANSITIONS__": "\n".join(lines),
    }
    text = prompts.template("continuous")
    for k, v in fill.items():
        text = text.replace(k, v)
    return text


# ----------------------------------------------------------------------------- 2. feature maps


def _evaluate_on_states(source: str, states: list[tuple[dict, int]], m: int) -> None:
    """Runs in a sandboxed child: load ``source`` and check m finite floats on every state."""
    fn = program.load(source, "terms", 2).fn
    for i, (state, t) in enumerate(states):
        out = fn(dict(state), t)
        values = _as_terms(out, m)
        if isinstance(values, str):
            raise ValueError(f"on recorded state {i} (t={t}): {values}")
    return None


def _as_terms(out: Any, m: int) -> np.ndarray | str:
    """The terms as a float vector, or a sentence saying what is wrong with them."""
    try:
        x = np.asarray(out, dtype=np.float64)
    except (TypeError, ValueError) as e:
        return f"terms returned something that is not a list of {m} floats ({type(e).__name__}: {e})"
    if x.ndim != 1:
        return f"terms returned {type(out).__name__} (shape {x.shape}), not a list of {m} floats"
    if len(x) != m:
        return f"terms returned {len(x)} values, expected {m}"
    if not np.isfinite(x).all():
        bad = [i for i in range(m) if not math.isfinite(x[i])]
        return f"terms returned non-finite values at positions {bad}"
    return x


def check_map(source: str, transitions: list[dict], m: int = TERMS,
              limits: sandbox.Limits = sandbox.Limits(time_s=VALIDATE_TIME_S)) -> str | None:
    """None if ``source`` loads and returns m finite floats on every recorded state, else why not."""
    try:
        program.check(source, "terms", 2)
    except program.ProgramError as e:
        return str(e)
    states = [(tr["state"], tr["t"]) for tr in transitions]
    outcome = sandbox.run(_evaluate_on_states, source, states, m, limits=limits)
    if not outcome.ok:
        return f"the feature map failed on the recorded states: {outcome.error}"
    return None


def map_from_reply(reply: str, transitions: list[dict], m: int = TERMS) -> tuple[str | None, str | None]:
    """(source, None) for a usable map in ``reply``, else (source or None, the error)."""
    try:
        source = program.extract_code(reply, "terms")
    except program.ProgramError as e:
        return None, str(e)
    error = check_map(source, transitions, m)
    return source, error


# ----------------------------------------------------------------------------- 3. rollouts (in workers)


def _worker_env(task: str, options: tuple):
    return parallel.worker_cache(("env", task, options), lambda: make_env(task, dict(options)))


def _worker_code(source: str):
    def build():
        program.check(source, "terms", 2)
        return compile(source, "controller.py", "exec")
    return parallel.worker_cache(("map", source), build)


def _fresh_terms(source: str) -> Callable:
    """The map loaded afresh, so module-level state never leaks between episodes."""
    ns = program.namespace({})
    exec(_worker_code(source), ns)
    return ns["terms"]


class _Deadline:
    """Raise sandbox.TimeUp in this (main) thread after ``seconds``; a no-op off the main thread."""

    def __init__(self, seconds: float | None):
        self.seconds = seconds
        self.armed = bool(seconds) and threading.current_thread() is threading.main_thread()

    def _alarm(self, signum, frame):
        raise sandbox.TimeUp(f"the rollout overran its time limit of {self.seconds:g} s")

    def __enter__(self):
        if self.armed:
            self.previous = signal.signal(signal.SIGALRM, self._alarm)
            signal.setitimer(signal.ITIMER_REAL, self.seconds)
        return self

    def __exit__(self, *exc):
        if self.armed:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, self.previous)


def play(task: str, options: tuple, source: str | None, m: int, rollout: ars.Rollout,
         time_limit_s: float | None = ROLLOUT_TIME_S) -> ars.Result:
    """Play one episode of ``clip(W @ normalize(phi(o, t)))``; any failure ends it, with evidence."""
    from c2c.envs.mujoco import to_vector
    env = _worker_env(task, options)
    low, high = env.action_space.low, env.action_space.high
    W, shift, scale = rollout.W, rollout.normalizer.shift, rollout.normalizer.scale
    rows: list[np.ndarray] = []
    total, steps, error = 0.0, 0, None
    state, info = env.reset(seed=rollout.seed)
    try:
        with _Deadline(time_limit_s):
            terms = _fresh_terms(source) if source is not None else None
            done = False
            while not done:
                if terms is None:
                    x = to_vector(state)
                else:
                    x = _as_terms(terms(state, steps), m)
                    if isinstance(x, str):
                        raise ValueError(x)
                if rollout.collect:
                    rows.append(x)
                action = np.minimum(np.maximum(W @ ((x - shift) / scale), low), high)
                state, reward, terminated, truncated, info = env.step(action)
                total += reward - rollout.reward_shift
                steps += 1
                done = terminated or truncated
    except (Exception, sandbox.TimeUp) as e:
        error = f"{type(e).__name__} at tick {steps}: {e}"
    stats = ars.Stats.of(np.array(rows) if rows else np.zeros((0, W.shape[1]))) if rollout.collect else None
    return ars.Result(float(total), steps, stats, error, info.get("x_displacement"))


class Player:
    """Plays ARS rollouts of one feature map (or the raw observation) through an executor, in order."""

    def __init__(self, task: str, source: str | None, m: int, executor, env_options: dict | None = None,
                 time_limit_s: float | None = ROLLOUT_TIME_S):
        self.args = (task, tuple(sorted((env_options or {}).items())), source, m)
        self.executor = executor
        self.time_limit_s = time_limit_s

    def __call__(self, rollouts: Sequence[ars.Rollout]) -> list[ars.Result]:
        return self.executor.map(play, [(*self.args, r, self.time_limit_s) for r in rollouts])


def feature_count(task: str, source: str | None, m: int = TERMS) -> int:
    return m if source is not None else len(make_env(task).names)


def fit_map(task: str, source: str | None, config: ars.ARSConfig, executor=None, *, m: int = TERMS,
            env_options: dict | None = None, time_limit_s: float | None = ROLLOUT_TIME_S,
            progress: bool = True, desc: str = "ARS") -> ars.Fit:
    """Fit W for the map ``source`` (``None``: the raw observation) by ARS on ``task``."""
    from tqdm.auto import tqdm
    executor = executor or parallel.SerialExecutor()
    env = make_env(task, env_options)
    actions = env.action_space.shape[0]
    env.close()
    features = feature_count(task, source, m)
    bar = tqdm(total=config.iterations, desc=desc, unit="it", disable=not progress, leave=True)

    def tick(point):
        bar.update(1)
        if "probe_return" in point:
            bar.set_postfix(probe=f"{point['probe_return']:.1f}", refresh=False)
    try:
        return ars.fit(config, actions, features, Player(task, source, m, executor, env_options, time_limit_s),
                       progress=tick)
    finally:
        bar.close()


def evaluate(task: str, source: str | None, W: np.ndarray, normalizer: ars.Normalizer, seeds: Sequence[int],
             executor=None, *, m: int = TERMS, env_options: dict | None = None,
             time_limit_s: float | None = ROLLOUT_TIME_S) -> dict:
    """Test episodes (normalizer frozen) on ``seeds``: per-seed returns, lengths, displacements, median."""
    executor = executor or parallel.SerialExecutor()
    player = Player(task, source, m, executor, env_options, time_limit_s)
    frozen = normalizer.frozen()
    results = player([ars.Rollout(np.asarray(W, dtype=np.float64), frozen, int(s), False) for s in seeds])
    env = make_env(task, env_options)
    dt = env.protocol()["dt"]
    env.close()
    disp = [r.displacement for r in results]
    out = {"seeds": [int(s) for s in seeds], "returns": [r.ret for r in results],
           "steps": [r.steps for r in results], "displacements": disp,
           "errors": [r.error for r in results], "median_return": statistics.median(r.ret for r in results),
           "env_steps": sum(r.steps for r in results)}
    if all(d is not None for d in disp):
        out["median_displacement"] = statistics.median(disp)
        out["mean_velocities"] = [d / (n * dt) if n else 0.0 for d, n in zip(disp, out["steps"])]
        out["median_velocity"] = statistics.median(out["mean_velocities"])
    return out


# ----------------------------------------------------------------------------- champions


def champion_dict(task: str, source: str | None, fit: ars.Fit, *, m: int, ars_config: ars.ARSConfig,
                  validation: dict | None, test: dict | None, env_options: dict | None = None,
                  **extra: Any) -> dict:
    """A stored champion: everything needed to play it again and what it scored."""
    return {"format": CHAMPION_FORMAT, "task": task, "env_options": dict(env_options or {}),
            "features": "feature_map" if source is not None else "raw_observation",
            "source": source, "terms": m if source is not None else None,
            "W": fit.W.tolist(), "normalizer": fit.normalizer.to_dict(), "ars": ars_config.to_dict(),
            "best_probe": fit.best_probe, "best_iteration": fit.best_iteration,
            "fit_env_steps": fit.env_steps, "fit_episodes": fit.episodes,
            "validation": validation, "test": test, **extra}


def load_champion(path: str | Path) -> dict:
    path = Path(path)
    if path.is_dir():
        path = path / "champion.json"
    data = json.loads(path.read_text(encoding="utf-8"))
    if data.get("format") != CHAMPION_FORMAT:
        raise ValueError(f"{path} is not a stored continuous champion (format {data.get('format')!r})")
    return data


def evaluate_champion(champion: dict, seeds: Sequence[int], executor=None) -> dict:
    source = champion["source"]
    if source is not None:
        error = program_error(source)
        if error:
            raise program.ProgramError(error)
    return evaluate(champion["task"], source, np.asarray(champion["W"]),
                    ars.Normalizer.from_dict(champion["normalizer"]), seeds, executor,
                    m=champion["terms"] or TERMS, env_options=champion.get("env_options"))


def program_error(source: str) -> str | None:
    try:
        sandbox.load_contained(source, "terms", 2)
    except program.ProgramError as e:
        return str(e)
    return None


# ----------------------------------------------------------------------------- 4. the run


class Synthesis:
    """One continuous run: transitions, L maps, their fits, selection, refits, baseline."""

    def __init__(self, config: Config, llm: LLM, out: str | Path, executor=None, *, progress: bool = True,
                 log: Callable[[str], None] | None = None):
        self.config = config
        self.llm = llm
        self.out = Path(out)
        self.executor = executor or parallel.SerialExecutor()
        self.progress = progress
        self.log = log or print

    def request(self, prompt: str, sample: int) -> Request:
        c = self.config
        return Request.user(prompt, model=c.model, max_tokens=c.max_tokens, sample=sample)

    def synthesize(self, record: RunRecord, prompt: str, transitions: list[dict]) -> list[dict]:
        """Ask for every map (all L before stopping in manual mode); keep each source or error."""
        maps, pending = [], []
        for sample in range(self.config.maps):
            t0 = time.perf_counter()
            try:
                cassette = self.llm.complete(self.request(prompt, sample))
            except PendingAnswer as e:
                pending.append(e)
                continue
            record.add_time("llm", time.perf_counter() - t0)
            exchange = record.add_exchange(cassette, purpose=f"feature map {sample}")
            source, error = map_from_reply(cassette.response.text, transitions, self.config.terms)
            index = record.add_program(source, exchange=exchange, error=error,
                                       digest=program.Program(source).digest if source else None)
            maps.append({"map": index, "sample": sample, "source": source, "error": error})
            if error:
                self.log(f"map {sample}: skipped: {error.splitlines()[0]}")
        if pending:
            raise PendingMaps(pending)
        return maps

    def fit(self, record: RunRecord, source: str | None, *, seed: int, purpose: str, map_index: int | None,
            test: bool) -> dict:
        c = self.config
        config = dataclasses.replace(c.ars, seed=seed)
        t0 = time.perf_counter()
        fit = fit_map(c.task, source, config, self.executor, m=c.terms, env_options=c.env_options,
                      time_limit_s=c.rollout_time_s, progress=self.progress,
                      desc=f"{purpose} {'raw' if map_index is None else map_index} seed {seed}")
        norm = fit.normalizer
        validation = evaluate(c.task, source, fit.W, norm, c.validation_seeds, self.executor, m=c.terms,
                              env_options=c.env_options, time_limit_s=c.rollout_time_s)
        tested = evaluate(c.task, source, fit.W, norm, c.test_seeds, self.executor, m=c.terms,
                          env_options=c.env_options, time_limit_s=c.rollout_time_s) if test else None
        record.add_time("fit", time.perf_counter() - t0)
        steps = fit.env_steps + validation["env_steps"] + (tested["env_steps"] if tested else 0)
        record.totals["env_steps"] += steps
        entry = {"index": len(record.data["fits"]), "purpose": purpose, "map": map_index, "ars_seed": seed,
                 **fit.to_dict(), "validation": validation, "test": tested, "total_env_steps": steps}
        record.data["fits"].append(entry)
        record.save()
        self.log(f"{purpose} of {'the raw observation' if map_index is None else f'map {map_index}'} "
                 f"(ARS seed {seed}): validation median {validation['median_return']:.2f}"
                 + (f", test median {tested['median_return']:.2f}" if tested else ""))
        return {"entry": entry, "fit": fit, "source": source}

    def median_refit(self, fits: list[dict]) -> dict:
        """The refit whose test median is the median of the refits' (the figure reported)."""
        ranked = sorted(fits, key=lambda f: f["entry"]["test"]["median_return"])
        return ranked[(len(ranked) - 1) // 2]

    def champion(self, chosen: dict, *, map_index: int | None, record: RunRecord) -> dict:
        c, e = self.config, chosen["entry"]
        return champion_dict(c.task, chosen["source"], chosen["fit"], m=c.terms,
                             ars_config=dataclasses.replace(c.ars, seed=e["ars_seed"]),
                             validation=e["validation"], test=e["test"], env_options=c.env_options,
                             map=map_index, fit_index=e["index"], run=str(record.path),
                             run_env_steps=record.totals["env_steps"])

    def run(self) -> RunRecord:
        c = self.config
        env = make_env(c.task, c.env_options)
        record = RunRecord.create(self.out / "run.json", kind="continuous",
                                  protocol={**c.to_dict(), "env": env.protocol(), "mission": MISSION,
                                            "llm_mode": self.llm.mode,
                                            "selection": "best validation median; report the median "
                                                         "refit's test median"},
                                  meta={"executor": self.executor.kind, "workers": self.executor.workers})
        env.close()
        record.data["fits"] = []
        try:
            transitions = random_transitions(c.task, c.random_steps, c.random_env_seed, c.random_action_seed,
                                             c.env_options)
            record.totals["env_steps"] += len(transitions)
            prompt = build_prompt(c.task, transitions, c)
            maps = self.synthesize(record, prompt, transitions)
            usable = [mp for mp in maps if mp["error"] is None]
            firsts = [self.fit(record, mp["source"], seed=c.fit_seed, purpose="fit", map_index=mp["map"],
                               test=False) for mp in usable]
            if firsts:
                best = max(firsts, key=lambda f: f["entry"]["validation"]["median_return"])  # first on ties
                chosen_map = best["entry"]["map"]
                record.data["selection"] = {"map": chosen_map, "by": "validation median",
                                            "validation": {f["entry"]["map"]: f["entry"]["validation"]["median_return"]
                                                           for f in firsts}}
                refits = [self.fit(record, best["source"], seed=s, purpose="refit", map_index=chosen_map, test=True)
                          for s in c.refit_seeds]
                chosen = self.median_refit(refits)
                champion = self.champion(chosen, map_index=chosen_map, record=record)
                champion["refit_test_medians"] = [f["entry"]["test"]["median_return"] for f in refits]
                _write_json(self.out / "champion.json", champion)
                record.set_champion({"map": chosen_map, "fit": chosen["entry"]["index"],
                                     "test_median": chosen["entry"]["test"]["median_return"],
                                     "validation_median": chosen["entry"]["validation"]["median_return"],
                                     "refit_test_medians": champion["refit_test_medians"],
                                     "file": "champion.json"})
            else:
                self.log("no usable feature map: nothing to fit")
            if c.baseline:
                raws = [self.fit(record, RAW, seed=s, purpose="baseline", map_index=None, test=True)
                        for s in c.refit_seeds]
                chosen = self.median_refit(raws)
                baseline = self.champion(chosen, map_index=None, record=record)
                baseline["refit_test_medians"] = [f["entry"]["test"]["median_return"] for f in raws]
                _write_json(self.out / "baseline.json", baseline)
                record.data["baseline"] = {"fit": chosen["entry"]["index"],
                                           "test_median": chosen["entry"]["test"]["median_return"],
                                           "refit_test_medians": baseline["refit_test_medians"],
                                           "file": "baseline.json"}
            record.finish("complete")
        except PendingMaps:
            record.finish("pending")
            raise
        except BaseException:
            record.finish("interrupted")
            raise
        return record


class PendingMaps(PendingAnswer):
    """Manual mode: one or more feature-map prompts wait for an answer (all were written)."""

    def __init__(self, pending: list[PendingAnswer]):
        self.pending = pending
        first = pending[0]
        super().__init__(first.key, first.prompt_path)
        keys = "\n".join(f"  {p.key}  prompt: {p.prompt_path}" for p in pending)
        self.args = (f"{len(pending)} feature-map prompt(s) need a manual answer:\n{keys}\n"
                     "Store each reply with:  c2c llm answer KEY REPLY.txt\n"
                     "then run the same command again: it continues from the recorded cassettes.",)

    def __str__(self) -> str:
        return self.args[0]


def _write_json(path: Path, data: dict) -> None:
    from c2c.llm.store import atomic_write_json
    atomic_write_json(path, data, allow_nan=False)


# ----------------------------------------------------------------------------- commands


EXIT_PENDING = 75


def add_fit_arguments(p) -> None:
    p.add_argument("task", help="a MuJoCo task, e.g. halfcheetah, invertedpendulum")
    p.add_argument("--maps", type=int, default=MAPS, help=f"feature maps to synthesize (L, default {MAPS})")
    p.add_argument("--budget", type=int, default=ars.ARSConfig().episodes,
                   help=f"ARS episodes per fit (default {ars.ARSConfig().episodes}: "
                        f"{ars.ITERATIONS} iterations of {ars.DIRECTIONS} directions, both signs)")
    p.add_argument("--workers", type=int, default=None, help="rollout workers (default: every local core)")
    p.add_argument("--executor", choices=parallel.EXECUTORS, default="process")
    p.add_argument("--address", default=None, help="Ray cluster address (with --executor ray)")
    p.add_argument("--llm", default=None, help="replay (default, or $C2C_LLM), record, rewrite, live, manual")
    p.add_argument("--model", default=DEFAULT_MODEL)
    p.add_argument("--no-baseline", action="store_true", help="skip the raw-observation ARS baseline")
    p.add_argument("--out", default=None, help="run folder (default runs/TASK-continuous)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def run_fit_cli(args) -> int:
    import sys

    from c2c.llm import CassetteMiss
    config = Config(task=args.task, maps=args.maps, model=args.model, baseline=not args.no_baseline,
                    ars=ars.ARSConfig.for_budget(args.budget))
    out = Path(args.out or f"runs/{args.task}-continuous")
    llm = LLM(args.llm)
    executor = parallel.make_executor(args.executor, args.workers, args.address)
    try:
        record = Synthesis(config, llm, out, executor, progress=not args.quiet).run()
    except PendingAnswer as e:
        print(f"\n{e}", file=sys.stderr)
        return EXIT_PENDING
    except CassetteMiss as e:
        print(f"\n{e}", file=sys.stderr)
        return 2
    finally:
        executor.close()
    print(fit_table(record))
    print(f"run record: {out / 'run.json'}")
    return 0


def fit_table(record: RunRecord) -> str:
    lines = [f"{'fit':>3} {'purpose':<8} {'map':>4} {'seed':>4} {'probe':>10} {'validation':>11} {'test':>10}",
             "-" * 56]
    for f in record.data.get("fits", []):
        test = f"{f['test']['median_return']:.2f}" if f["test"] else "-"
        lines.append(f"{f['index']:>3} {f['purpose']:<8} {'raw' if f['map'] is None else f['map']!s:>4} "
                     f"{f['ars_seed']:>4} {f['best_probe']:>10.2f} {f['validation']['median_return']:>11.2f} "
                     f"{test:>10}")
    for p in record.programs:
        if p["error"]:
            lines.append(f"map {p['index']}: skipped: {p['error'].splitlines()[0]}")
    ch, base = record["champion"], record.data.get("baseline")
    if ch:
        lines.append(f"champion: map {ch['map']}, test median {ch['test_median']:.2f} "
                     f"(median of refits {', '.join(f'{v:.2f}' for v in ch['refit_test_medians'])})")
    if base:
        lines.append(f"raw-observation ARS: test median {base['test_median']:.2f}")
    t = record.totals
    lines.append(f"totals: {t['calls']} calls, {t['input_tokens'] + t['output_tokens']:,} tokens"
                 f"{' (estimated)' if t['tokens_estimated'] else ''}, {t['env_steps']:,} env steps")
    return "\n".join(lines)


def add_eval_arguments(p) -> None:
    p.add_argument("champion", help="a stored champion JSON (or a run folder holding champion.json)")
    p.add_argument("--seeds", type=int, nargs="+", default=list(TEST_SEEDS))
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--executor", choices=parallel.EXECUTORS, default="process")
    p.add_argument("--address", default=None)


def run_eval_cli(args) -> int:
    import sys
    try:
        champion = load_champion(args.champion)
    except (OSError, ValueError) as e:
        print(f"c2c eval-fit: {e}", file=sys.stderr)
        return 2
    executor = parallel.make_executor(args.executor, args.workers, args.address)
    try:
        result = evaluate_champion(champion, args.seeds, executor)
    except program.ProgramError as e:
        print(f"c2c eval-fit: {args.champion}: {e}", file=sys.stderr)
        return 2
    finally:
        executor.close()
    print(eval_table(champion, result))
    return 0


def eval_table(champion: dict, result: dict) -> str:
    lines = [f"{champion['task']}: {champion['features'].replace('_', ' ')}",
             f"{'seed':>6} {'return':>10} {'steps':>6} {'displacement':>13}  end", "-" * 46]
    for s, r, n, d, e in zip(result["seeds"], result["returns"], result["steps"], result["displacements"],
                             result["errors"]):
        disp = f"{d:.2f}" if d is not None else "-"
        lines.append(f"{s:>6} {r:>10.2f} {n:>6} {disp:>13}  {e or ''}")
    lines.append(f"median return {result['median_return']:.2f}"
                 + (f", median displacement {result['median_displacement']:.2f} m, median mean velocity "
                    f"{result['median_velocity']:.3f} m/s" if "median_displacement" in result else ""))
    return "\n".join(lines)
