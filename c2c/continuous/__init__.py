"""Continuous control: the LLM writes a feature map, Augmented Random Search fits its weights.

The method of the paper's MuJoCo section (reference-facts section 3), in order:

1. ``random_transitions``: drive the task with uniform random actions and keep
   the transitions; every 6th goes into the prompt. As in the paper, each map
   gets a fresh sample (``sample_seeds``: map i uses env seed
   ``random_env_seed + i`` and action seed ``random_action_seed + i``);
   ``shared_sample`` gives the reference code's single sample for all maps.
   The prompt (``build_prompt``) is the paper's information and no more
   (``prompt="paper"``, reference-facts 3c) or c2c's richer first prompt
   (``prompt="informative"``).
2. ``synthesize``: ask for L independent feature maps ``terms(state, t)`` of m
   terms (map i's prompt, sample index i). A map that fails to load, reads a
   name the observation does not have, or does not return m finite floats on
   its own sample's states, is kept with its error and skipped.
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
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from c2c import ars, parallel, program, prompts, sandbox
from c2c.envs.mujoco import ACTUATOR_FORCE, BODY_BLOCKS
from c2c.envs.mujoco import VERSIONS as ENV_VERSIONS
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
PROMPT = "paper"                         # the default prompt (prompts.CONTINUOUS_PROMPTS)
VALIDATION_SEEDS = tuple(range(3000, 3010))
TEST_SEEDS = tuple(range(4000, 4010))
FIT_SEED = 0                             # ARS direction seed of each map's first fit
REFIT_SEEDS = (1, 2, 3)                  # the selected map's refits (and the baseline's fits)
ROLLOUT_TIME_S = 60.0                    # one episode; beyond it the rollout fails with TimeUp
VALIDATE_TIME_S = 20.0                   # loading a map and running it on the recorded states
MISSION = "Earn the highest episode return you can."
CHAMPION_FORMAT = "c2c-continuous-champion-1"
RAW = None                               # the feature "map" of the baseline: the raw observation

# Observation blocks left out of the transition lines for wide observations: name prefix -> title
# (the informative prompt shows the titles). Body blocks are <prefix>_<body>_<i>, the actuator
# forces <prefix>_<velocity name>.
BLOCKS = {"com_inertia": "inertia (cinert)", "com_velocity": "centre-of-mass velocity (cvel)",
          "external_contact_force": "external contact force (cfrc_ext)",
          ACTUATOR_FORCE: "actuator force (qfrc_actuator)"}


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
    prompt: str = PROMPT                 # "paper" or "informative" (prompts.CONTINUOUS_PROMPTS)
    shared_sample: bool = False          # True: one sample of random transitions for every map
    validation_seeds: tuple[int, ...] = VALIDATION_SEEDS
    test_seeds: tuple[int, ...] = TEST_SEEDS
    fit_seed: int = FIT_SEED
    refit_seeds: tuple[int, ...] = REFIT_SEEDS
    baseline: bool = True
    rollout_time_s: float = ROLLOUT_TIME_S
    ars: ars.ARSConfig = field(default_factory=ars.ARSConfig)
    env_options: dict = field(default_factory=dict)

    def __post_init__(self):
        from c2c.errors import BadValue, require_int
        if self.prompt not in prompts.CONTINUOUS_PROMPTS:
            raise BadValue(f"prompt must be one of {', '.join(prompts.CONTINUOUS_PROMPTS)}, got {self.prompt!r}")
        for name in ("maps", "terms", "max_tokens"):
            require_int(name, getattr(self, name), 1)
        seeds = [self.random_env_seed, self.random_action_seed, self.fit_seed, *self.validation_seeds,
                 *self.test_seeds, *self.refit_seeds]
        if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
            raise BadValue(f"seeds must be integers >= 0; got {seeds}")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["ars"] = self.ars.to_dict()
        for k in ("validation_seeds", "test_seeds", "refit_seeds"):
            d[k] = list(d[k])
        return d

    # What a run recorded before a field existed did: the informative prompt, one shared sample.
    LEGACY = {"prompt": prompts.LEGACY_CONTINUOUS_PROMPT, "shared_sample": True}

    @classmethod
    def from_protocol(cls, protocol: dict) -> "Config":
        """The Config of a recorded run (its protocol), old runs included (see ``LEGACY``)."""
        fields = {f.name for f in dataclasses.fields(cls)}
        kw = {**cls.LEGACY, **{k: v for k, v in protocol.items() if k in fields}}
        if isinstance(kw.get("ars"), dict):
            kw["ars"] = ars.ARSConfig.from_dict(kw["ars"])
        for k in ("validation_seeds", "test_seeds", "refit_seeds"):
            if k in kw:
                kw[k] = tuple(kw[k])
        return cls(**kw)


def make_env(task: str, env_options: dict | None = None):
    """The MuJoCo task ``task`` with ``env_options``; bad names and options raise :class:`c2c.errors.C2CError`."""
    from c2c.envs import spec
    from c2c.envs.mujoco import MujocoTask
    from c2c.errors import BadOption, BadValue, UnknownName
    if spec(task).family != "mujoco":
        raise UnknownName(f"{task!r} is not a MuJoCo task; `c2c envs --family mujoco` lists them")
    try:
        return MujocoTask(task, **(env_options or {}))    # its own messages name the version's options
    except TypeError as e:
        raise BadOption(str(e)) from e
    except ValueError as e:
        raise BadValue(str(e)) from e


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


def sample_seeds(config: Config, index: int) -> tuple[int, int]:
    """(env seed, action seed) of map ``index``'s sample of random transitions.

    A fresh sample per map, as in the paper: the configured seeds plus the map index
    (``random_env_seed + index``, ``random_action_seed + index``), so map 0 sees the sample a
    shared run would. With ``shared_sample`` (the reference code, and every run recorded before
    the option existed) every map gets the configured seeds.
    """
    if config.shared_sample:
        return config.random_env_seed, config.random_action_seed
    return config.random_env_seed + index, config.random_action_seed + index


def map_samples(config: Config) -> list[dict]:
    """Per map: its seeds, its random transitions and its prompt.

    A sample (and its prompt) is drawn once per distinct pair of seeds; ``env_steps`` counts
    the steps of a sample at its first use only.
    """
    drawn: dict[tuple[int, int], tuple[list[dict], str]] = {}
    out = []
    for index in range(config.maps):
        seeds = sample_seeds(config, index)
        fresh = seeds not in drawn
        if fresh:
            transitions = random_transitions(config.task, config.random_steps, *seeds,
                                             env_options=config.env_options)
            drawn[seeds] = (transitions, build_prompt(config.task, transitions, config))
        transitions, prompt = drawn[seeds]
        out.append({"map": index, "env_seed": seeds[0], "action_seed": seeds[1], "transitions": transitions,
                    "prompt": prompt, "env_steps": len(transitions) if fresh else 0})
    return out


def _block_of(name: str) -> str | None:
    return next((prefix for prefix in BLOCKS if name.startswith(prefix + "_")), None)


def shown_names(names: Sequence[str], full_state_max: int = FULL_STATE_MAX) -> tuple[list[str], dict]:
    """The names shown in transition lines, and the omitted blocks (prefix -> names).

    Observations wider than ``full_state_max`` (Ant's contact forces, the humanoids' 348) keep
    their joint positions and velocities in the transition lines and leave out the blocks of
    ``BLOCKS``: at 40 lines of two states each, every name of a humanoid state would make the
    prompt several hundred thousand characters long. The prompt then names what it left out
    (``block_pattern``).
    """
    if len(names) <= full_state_max:
        return list(names), {}
    omitted: dict[str, list[str]] = {}
    kept = []
    for name in names:
        block = _block_of(name)
        if block is None:
            kept.append(name)
        else:
            omitted.setdefault(block, []).append(name)
    return kept, omitted


def block_pattern(prefix: str, names: Sequence[str]) -> str:
    """The names of an omitted block in one phrase, e.g. ``com_velocity_<body>_<i> for i in 0..5 and
    <body> in torso, lwaist``; expanding it gives ``names`` again, in order."""
    rest = [name[len(prefix) + 1:] for name in names]
    if prefix in BODY_BLOCKS:
        bodies = list(dict.fromkeys(r.rsplit("_", 1)[0] for r in rest))
        return f"{prefix}_<body>_<i> for i in 0..{BODY_BLOCKS[prefix] - 1} and <body> in {', '.join(bodies)}"
    return f"{prefix}_<name> for <name> in {', '.join(rest)}"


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
             "here to keep this prompt short. They are these blocks:"]
    for prefix, names in omitted.items():
        lines.append(f"  {BLOCKS[prefix]}: {block_pattern(prefix, names)}")
    return "\n".join(lines) + "\n"


def _abridged_text(omitted: dict, total: int, kept: int) -> str:
    """The paper prompt's one note for wide observations: which names the lines leave out."""
    if not omitted:
        return ""
    return (f"To keep this prompt short, the states below show {kept} of their {total} fields. Every state also "
            f"holds the other {total - kept}, named:\n"
            + "".join(f"- {block_pattern(prefix, names)}\n" for prefix, names in omitted.items()))


def build_prompt(task: str, transitions: list[dict], config: Config | None = None) -> str:
    """The feature-map prompt for ``transitions`` in the style ``config.prompt`` names."""
    c = config or Config(task)
    if c.prompt == "paper":
        return _paper_prompt(transitions, c)
    return _informative_prompt(task, transitions, c)


def _paper_prompt(transitions: list[dict], c: Config) -> str:
    """The paper's information and no more (reference-facts 3c): no mission, actuators, bounds,
    time step, episode cap, normalizer or clipping; the names reach the model as the keys of the
    transitions' JSON states."""
    names = list(transitions[0]["state"])
    kept, omitted = shown_names(names, c.full_state_max)
    lines = transition_lines(transitions, kept, c.shown_every, c.decimals)
    fill = {"__M__": str(c.terms), "__FIRST__": names[0], "__DECIMALS__": str(c.decimals),
            "__ABRIDGED__": _abridged_text(omitted, len(names), len(kept)), "__TRANSITIONS__": "\n".join(lines)}
    text = prompts.template(prompts.CONTINUOUS_PROMPTS["paper"])
    for k, v in fill.items():
        text = text.replace(k, v)
    return text


def _informative_prompt(task: str, transitions: list[dict], c: Config) -> str:
    """c2c's first prompt, kept byte for byte: recorded runs replay their cassettes through it."""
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
    text = prompts.template(prompts.CONTINUOUS_PROMPTS["informative"])
    for k, v in fill.items():
        text = text.replace(k, v)
    return text


# ----------------------------------------------------------------------------- 2. feature maps


ABSENT_KEPT = 50                         # absent names a check reports at most


class _WatchedState(dict):
    """A state that notes each name it is asked for but does not hold: ``state[k]``,
    ``state.get(k, default)``, ``state.setdefault(k, ...)``, ``state.pop(k, default)``.
    ``k in state`` is a guard, not a read, and is not noted."""

    __slots__ = ("_absent", "_where")

    def __init__(self, values: dict, absent: dict, where: tuple[int, int]):
        super().__init__(values)
        self._absent, self._where = absent, where

    def _note(self, key: Any) -> None:
        try:
            held = dict.__contains__(self, key)
        except TypeError:                    # an unhashable key: dict itself raises below
            return
        if not held and len(self._absent) < ABSENT_KEPT:
            self._absent.setdefault(key if isinstance(key, str) else repr(key), self._where)

    def __missing__(self, key):
        self._note(key)
        raise KeyError(key)

    def get(self, key, default=None):
        self._note(key)
        return dict.get(self, key, default)

    def setdefault(self, key, default=None):
        self._note(key)
        return dict.setdefault(self, key, default)

    def pop(self, key, *default):
        self._note(key)
        return dict.pop(self, key, *default)


def _evaluate_on_states(source: str, states: list[tuple[dict, int]], m: int) -> dict | None:
    """Runs in a sandboxed child: load ``source``, check m finite floats on every state, and note
    every name it reads that the state does not hold.

    Returns None when all is well, or, when the map read absent names, a report
    ``{"absent": [names], "state": i, "t": t, "failure": why the map then failed or None}``
    (the parent writes the message: it knows the names, and is not bound by an error's length).
    Any other failure raises, as before.
    """
    fn = program.load(source, "terms", 2).fn
    absent: dict[str, tuple[int, int]] = {}

    def report(failure: str | None) -> dict:
        state, t = next(iter(absent.values()))
        return {"absent": list(absent), "state": state, "t": t, "failure": failure}

    for i, (state, t) in enumerate(states):
        try:
            out = fn(_WatchedState(state, absent, (i, t)), t)
        except Exception as e:
            if absent:
                return report(sandbox.describe(e))
            raise
        values = _as_terms(out, m)
        if isinstance(values, str):
            if absent:
                return report(f"on recorded state {i} (t={t}): {values}")
            raise ValueError(f"on recorded state {i} (t={t}): {values}")
    return report(None) if absent else None


def absent_names_error(report: dict, names: Sequence[str]) -> str:
    """The check's message for a map that reads names the observation does not have."""
    absent = ", ".join(repr(n) for n in report["absent"])
    lines = [f"the feature map reads names the observation does not have: {absent} "
             f"(first on recorded state {report['state']}, t={report['t']})",
             "A name that is not in the state never holds a value: a term built on it would stay at its "
             "default (or fail), whatever the system does."]
    if report.get("failure"):
        lines.append(f"The map then failed: {report['failure']}")
    lines.append(f"The state's {len(names)} names are: {', '.join(names)}")
    return "\n".join(lines)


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
    """None if ``source`` loads, reads only names the states hold and returns m finite floats on
    every recorded state (``transitions``: the map's own sample), else why not."""
    try:
        program.check(source, "terms", 2)
    except program.ProgramError as e:
        return str(e)
    states = [(tr["state"], tr["t"]) for tr in transitions]
    outcome = sandbox.run(_evaluate_on_states, source, states, m, limits=limits)
    if not outcome.ok:
        return f"the feature map failed on the recorded states: {outcome.error}"
    if outcome.value:
        return absent_names_error(outcome.value, list(transitions[0]["state"]))
    return None


def absent_names_problem(source: str, transitions: list[dict], m: int = TERMS,
                         limits: sandbox.Limits = sandbox.Limits(time_s=VALIDATE_TIME_S)) -> str | None:
    """The absent-name part of ``check_map`` alone (for stored champions): the message when
    ``source`` reads names the states do not hold, else None (whatever else may be wrong)."""
    states = [(tr["state"], tr["t"]) for tr in transitions]
    outcome = sandbox.run(_evaluate_on_states, source, states, m, limits=limits)
    if outcome.ok and outcome.value:
        return absent_names_error(outcome.value, list(transitions[0]["state"]))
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


def play(task: str, options: tuple, source: str | None, m: int, rollout: ars.Rollout,
         time_limit_s: float | None = ROLLOUT_TIME_S) -> ars.Result:
    """Play one episode of ``clip(W @ normalize(phi(o, t)))`` in a fresh contained child.

    Called in an executor worker (or the host), which keeps the env; the child
    plays a copy of it and loads the map afresh, so module-level state never
    leaks between episodes. Any failure ends the episode, with evidence.
    """
    env = _worker_env(task, options)
    limits = sandbox.Limits(time_s=time_limit_s or sandbox.DEFAULT_TIME_S)
    outcome = sandbox.run(_play_child, env, source, m, rollout, limits=limits)
    if not outcome.ok:
        return ars.Result(0.0, 0, None, f"{outcome.status}: {outcome.error}", None)
    r = outcome.value
    stats = r["stats"] and ars.Stats(r["stats"]["n"], np.array(r["stats"]["mean"], dtype=np.float64),
                                     np.array(r["stats"]["S"], dtype=np.float64),
                                     np.array(r["stats"]["varied"], dtype=bool))
    return ars.Result(r["ret"], r["steps"], stats, r["error"], r["displacement"])


def _play_child(env, source: str | None, m: int, rollout: ars.Rollout) -> dict:
    """Runs in the contained child: the episode, returned as JSON (floats round-trip exactly)."""
    from c2c.envs.mujoco import to_vector
    low, high = env.action_space.low, env.action_space.high
    W, shift, scale = rollout.W, rollout.normalizer.shift, rollout.normalizer.scale
    rows: list[np.ndarray] = []
    total, steps, error, info = 0.0, 0, None, {}
    state, info = env.reset(seed=rollout.seed)
    try:
        terms = program.load(source, "terms", 2).fn if source is not None else None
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
        error = sandbox.bound(f"{type(e).__name__} at tick {steps}: {sandbox.message_of(e)}")
    stats = None
    if rollout.collect:
        st = ars.Stats.of(np.array(rows) if rows else np.zeros((0, W.shape[1])))
        stats = {"n": st.n, "mean": st.mean.tolist(), "S": st.S.tolist(), "varied": st.varied.tolist()}
    return {"ret": float(total), "steps": steps, "stats": stats, "error": error,
            "displacement": info.get("x_displacement")}


class Player:
    """Plays ARS rollouts of one feature map (or the raw observation) through an executor, in order."""

    def __init__(self, task: str, source: str | None, m: int, executor, env_options: dict | None = None,
                 time_limit_s: float | None = ROLLOUT_TIME_S):
        self.args = (task, tuple(sorted((env_options or {}).items())), source, m)
        self.executor = executor
        self.time_limit_s = time_limit_s

    def __call__(self, rollouts: Sequence[ars.Rollout]) -> list[ars.Result]:
        return self.executor.map(play, [(*self.args, r, self.time_limit_s) for r in rollouts])


def feature_count(task: str, source: str | None, m: int = TERMS, env_options: dict | None = None) -> int:
    """m for a map, else the raw observation's size (which depends on the env version and options)."""
    if source is not None:
        return m
    env = make_env(task, env_options)
    env.close()
    return len(env.names)


def fit_map(task: str, source: str | None, config: ars.ARSConfig, executor=None, *, m: int = TERMS,
            env_options: dict | None = None, time_limit_s: float | None = ROLLOUT_TIME_S,
            progress: bool = True, desc: str = "ARS") -> ars.Fit:
    """Fit W for the map ``source`` (``None``: the raw observation) by ARS on ``task``."""
    from tqdm.auto import tqdm
    executor = executor or parallel.SerialExecutor()
    env = make_env(task, env_options)
    actions = env.action_space.shape[0]
    env.close()
    features = feature_count(task, source, m, env_options)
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


def load_champion(path: str | Path, env_version: str | None = None) -> dict:
    """A stored champion, checked (``champion_problem``); :class:`c2c.errors.BadValue` says what is wrong.

    ``env_version`` (``"v4"`` or ``"v5"``) replaces the env version the champion was stored with.
    """
    from c2c.errors import BadValue, read_text
    path = Path(path)
    if path.is_dir():
        path = path / "champion.json"
    try:
        data = json.loads(read_text(path, "stored champion (champion.json or baseline.json)"))
    except json.JSONDecodeError as e:
        raise BadValue(f"{path} is not valid JSON ({e})") from None
    if not isinstance(data, dict) or data.get("format") != CHAMPION_FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise BadValue(f"{path} is not a stored continuous champion (format {found!r}, "
                       f"expected {CHAMPION_FORMAT!r})")
    if env_version is not None:
        options = {k: v for k, v in (data.get("env_options") or {}).items() if k != "version"}
        data["env_options"] = options if env_version == "v5" else {**options, "version": env_version}
    problem = champion_problem(data)
    if problem:
        raise BadValue(f"{path}: {problem}")
    return data


def champion_problem(champion: dict) -> str | None:
    """None if the champion can be played, else what is wrong: its task, env options, feature
    kind, source and term count, the shape of W against the task's action count and the map's
    term count (or the raw observation's size), the normalizer's length."""
    from c2c.envs.mujoco import TASKS
    task, options = champion.get("task"), champion.get("env_options") or {}
    if task not in TASKS:
        return f"unknown task {task!r} (the MuJoCo tasks are: {', '.join(TASKS)})"
    if not isinstance(options, dict):
        return f"env_options must be a JSON object, got {type(options).__name__}"
    features, source, terms = champion.get("features"), champion.get("source"), champion.get("terms")
    if features == "feature_map":
        if not isinstance(source, str) or not source.strip():
            return "a feature-map champion needs its map's source (a string)"
        if not isinstance(terms, int) or isinstance(terms, bool) or terms < 1:
            return f"a feature-map champion needs its term count (a positive integer), got {terms!r}"
    elif features == "raw_observation":
        if source is not None:
            return "a raw-observation champion has no source (source must be null)"
    else:
        return f"features must be 'feature_map' or 'raw_observation', got {features!r}"
    try:
        env = make_env(task, options)
    except (TypeError, ValueError) as e:
        return f"its env options do not build {task}: {e}"
    actions, size, version = env.action_space.shape[0], len(env.names), env.version
    env.close()
    width = terms if features == "feature_map" else size
    what = f"{terms} terms" if features == "feature_map" else f"the {size} values of the raw observation"
    try:
        W = np.asarray(champion.get("W"), dtype=np.float64)
    except (TypeError, ValueError):
        return "W is not a matrix of numbers"
    if W.shape != (actions, width):
        return (f"W has shape {W.shape}, but {task} ({version}) has {actions} action(s) and this champion "
                f"{what}: W must be {actions} x {width} (one row per action, one column per feature)")
    if not np.isfinite(W).all():
        return "W holds non-finite values"
    norm = champion.get("normalizer")
    if not isinstance(norm, dict) or not {"n", "mean", "S", "varied"} <= set(norm):
        return "the normalizer must be an object with n, mean, S and varied"
    for key in ("mean", "S", "varied"):
        if not isinstance(norm[key], list) or len(norm[key]) != width:
            length = len(norm[key]) if isinstance(norm[key], list) else type(norm[key]).__name__
            return f"the normalizer's {key} has length {length}, but W has {width} columns"
    return None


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
        sandbox.trial(source, "terms", 2)
    except program.ProgramError as e:
        return str(e)
    return None


# ----------------------------------------------------------------------------- 4. the run


def finished_fit(record: RunRecord, source: str | None, *, seed: int, purpose: str, map_index: int | None,
                 test: bool) -> dict | None:
    """The fit entry an unfinished run of the same protocol already finished for this map and seed, if any.

    A run that was interrupted (or stopped for manual answers) is continued from what it
    wrote: its protocol is the same (``RunRecord.create`` checks), so a fit of the same
    purpose, program text and ARS seed is the same computation, and its stored W,
    normalizer and evaluations are taken as they are instead of being fitted again.
    """
    old = record.previous
    if not old:
        return None
    programs = old.get("programs", [])
    for entry in old.get("fits", []):
        if (entry.get("purpose"), entry.get("map"), entry.get("ars_seed")) != (purpose, map_index, seed):
            continue
        if (entry.get("test") is not None) != test or entry.get("validation") is None:
            continue
        if map_index is not None:
            if not (0 <= map_index < len(programs)) or programs[map_index].get("source") != source:
                continue
        elif source != RAW:
            continue
        return entry
    return None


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

    def synthesize(self, record: RunRecord, samples: list[dict]) -> list[dict]:
        """Ask for every map (all L before stopping in manual mode); keep each source or error.

        ``samples`` (see ``map_samples``): map i is asked with ``samples[i]["prompt"]`` and checked
        on the states of its own ``samples[i]["transitions"]``.
        """
        maps, pending = [], []
        for sample in range(self.config.maps):
            prompt, transitions = samples[sample]["prompt"], samples[sample]["transitions"]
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
            maps.append({"map": index, "sample": sample, "source": source, "error": error,
                         "env_seed": samples[sample]["env_seed"], "action_seed": samples[sample]["action_seed"]})
            if error:
                self.log(f"map {sample}: skipped: {error.splitlines()[0]}")
        if pending:
            raise PendingMaps(pending)
        return maps

    def fit(self, record: RunRecord, source: str | None, *, seed: int, purpose: str, map_index: int | None,
            test: bool) -> dict:
        c = self.config
        done = finished_fit(record, source, seed=seed, purpose=purpose, map_index=map_index, test=test)
        if done is not None:
            entry = record.add_fit(done, continued=True)
            self.log(f"{purpose} of {'the raw observation' if map_index is None else f'map {map_index}'} "
                     f"(ARS seed {seed}): continued from the unfinished run at {record.path}")
            return {"entry": entry, "fit": ars.Fit.from_dict(entry), "source": source}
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
        entry = record.add_fit({"purpose": purpose, "map": map_index, "ars_seed": seed, **fit.to_dict(),
                                "validation": validation, "test": tested, "total_env_steps": steps})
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
                                  protocol={**c.to_dict(), "env": env.protocol(),
                                            "mission": MISSION if c.prompt == "informative" else None,
                                            "llm_mode": self.llm.mode,
                                            "selection": "best validation median; report the median "
                                                         "refit's test median"},
                                  meta={"executor": self.executor.kind, "workers": self.executor.workers})
        env.close()
        record.put("fits", [])
        try:
            samples = map_samples(c)
            record.put("samples", [{"map": s["map"], "env_seed": s["env_seed"], "action_seed": s["action_seed"],
                                    "steps": len(s["transitions"]), "shared": c.shared_sample} for s in samples])
            record.totals["env_steps"] += sum(s["env_steps"] for s in samples)
            maps = self.synthesize(record, samples)
            usable = [mp for mp in maps if mp["error"] is None]
            firsts = [self.fit(record, mp["source"], seed=c.fit_seed, purpose="fit", map_index=mp["map"],
                               test=False) for mp in usable]
            if firsts:
                best = max(firsts, key=lambda f: f["entry"]["validation"]["median_return"])  # first on ties
                chosen_map = best["entry"]["map"]
                record.put("selection", {"map": chosen_map, "by": "validation median",
                                         "validation": {f["entry"]["map"]: f["entry"]["validation"]["median_return"]
                                                        for f in firsts}})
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
                record.put("baseline", {"fit": chosen["entry"]["index"],
                                        "test_median": chosen["entry"]["test"]["median_return"],
                                        "refit_test_medians": baseline["refit_test_medians"],
                                        "file": "baseline.json"})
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
                     "Store each reply with:  c2c llm answer KEY REPLY.txt --answered-by NAME\n"
                     "then run the same command again: it continues from the recorded cassettes.",)

    def __str__(self) -> str:
        return self.args[0]


def _write_json(path: Path, data: dict) -> None:
    from c2c.llm.store import atomic_write_json
    atomic_write_json(path, data, allow_nan=False)


# ----------------------------------------------------------------------------- commands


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
    from c2c.llm import PROVIDERS
    p.add_argument("--provider", choices=PROVIDERS, default=None,
                   help="the LLM provider, part of every cassette key (default: $C2C_PROVIDER, else anthropic)")
    p.add_argument("--base-url", default=None, metavar="URL",
                   help="where live calls go, e.g. http://127.0.0.1:8000/v1 (default: $C2C_BASE_URL, else the "
                        "provider's API); not part of the key, kept in provenance")
    p.add_argument("--prompt", choices=tuple(prompts.CONTINUOUS_PROMPTS), default=PROMPT,
                   help="the feature-map prompt: 'paper' (default: the paper's information and no more) or "
                        "'informative' (c2c's richer prompt: mission, actuators and bounds, time step, cap, "
                        "how the terms are standardised and clipped)")
    p.add_argument("--shared-sample", action="store_true",
                   help="show every map the same random transitions (the reference code) instead of a fresh "
                        "sample per map (the paper)")
    p.add_argument("--env-version", choices=ENV_VERSIONS, default="v5",
                   help="Gymnasium's v5 ids (default) or v4, the ids the paper ran")
    p.add_argument("--no-baseline", action="store_true", help="skip the raw-observation ARS baseline")
    p.add_argument("--out", default=None, help="run folder (default runs/TASK-continuous)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")


def run_fit_cli(args) -> int:
    import sys

    from c2c.errors import EXIT_PENDING
    config = Config(task=args.task, maps=args.maps, model=args.model, baseline=not args.no_baseline,
                    ars=ars.ARSConfig.for_budget(args.budget), prompt=getattr(args, "prompt", PROMPT),
                    shared_sample=getattr(args, "shared_sample", False),
                    env_options=env_version_options(getattr(args, "env_version", "v5")))
    out = Path(args.out or f"runs/{args.task}-continuous")
    llm = LLM(args.llm)
    executor = parallel.make_executor(args.executor, args.workers, args.address)
    try:
        record = Synthesis(config, llm, out, executor, progress=not args.quiet).run()
    except PendingAnswer as e:
        print(f"\n{e}", file=sys.stderr)
        return EXIT_PENDING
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
    p.add_argument("--env-version", choices=ENV_VERSIONS, default=None,
                   help="play on Gymnasium's v5 or v4 ids (default: the version the champion was fitted on)")


def env_version_options(version: str | None) -> dict:
    """The env options that select ``version`` (v5, the default, adds none: old protocols stay as they were)."""
    return {} if version in (None, "v5") else {"version": version}


def run_eval_cli(args) -> int:
    """Play a stored champion on the seeds; exit 2 for a champion that cannot be played, 1 when
    an episode failed (no median is reported when every one did)."""
    import sys
    champion = load_champion(args.champion, env_version=getattr(args, "env_version", None))
    if champion["source"] is not None:       # no silent zeros: a map fitted on other names is refused
        states = random_transitions(champion["task"], 24, env_options=champion.get("env_options"))
        problem = absent_names_problem(champion["source"], states, champion["terms"])
        if problem:
            print(f"c2c eval-fit: {args.champion}: {problem}", file=sys.stderr)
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
    failed = [e for e in result["errors"] if e]
    if failed:
        print(f"c2c eval-fit: {len(failed)} of {len(result['errors'])} episodes failed; the first: {failed[0]}",
              file=sys.stderr)
        return 1
    return 0


def eval_table(champion: dict, result: dict) -> str:
    lines = [f"{champion['task']}: {champion['features'].replace('_', ' ')}",
             f"{'seed':>6} {'return':>10} {'steps':>6} {'displacement':>13}  end", "-" * 46]
    for s, r, n, d, e in zip(result["seeds"], result["returns"], result["steps"], result["displacements"],
                             result["errors"]):
        disp = f"{d:.2f}" if d is not None else "-"
        lines.append(f"{s:>6} {r:>10.2f} {n:>6} {disp:>13}  {e or ''}")
    failed = [e for e in result["errors"] if e]
    if failed and len(failed) == len(result["errors"]):
        lines.append(f"every episode failed ({len(failed)} of {len(failed)}): no median return. "
                     f"The first error: {failed[0]}")
        return "\n".join(lines)
    lines.append(f"median return {result['median_return']:.2f}"
                 + (f", median displacement {result['median_displacement']:.2f} m, median mean velocity "
                    f"{result['median_velocity']:.3f} m/s" if "median_displacement" in result else ""))
    if failed:
        lines.append(f"{len(failed)} of {len(result['errors'])} episodes failed: their returns stop at the "
                     f"failure and count in the median. The first error: {failed[0]}")
    return "\n".join(lines)
