"""Step 3 of a continuous run: playing a feature map's episodes in workers, fitting W, evaluating.

``play`` runs one episode of ``a = clip(W @ normalize(phi(o, t)), low, high)``
in a fresh contained child, called in an executor worker (:mod:`c2c.parallel`)
that keeps the env; ``Player`` plays ARS's rollouts through an executor;
``fit_map`` fits ``W`` by ARS (:mod:`c2c.ars`) and ``evaluate`` plays the
fitted map, its normalizer frozen, on seeds.
"""
from __future__ import annotations

import statistics
from typing import Sequence

import numpy as np

from c2c import ars, parallel, program, sandbox
from c2c.continuous.checks import _as_terms
from c2c.continuous.config import ROLLOUT_TIME_S, TERMS, make_env
from c2c.envs.mujoco import to_vector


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


class LinearPolicy:
    """The one continuous decision: ``a = clip(W @ ((phi(o, t) - shift) / scale), low, high)``.

    ``terms`` is the loaded map (``phi``), or None for the raw observation. The
    fit's rollouts, the test episodes and ``c2c latency`` all decide through it.
    :meth:`features` checks what the map returns (a ``ValueError`` says what is
    wrong); :meth:`act` is the linear part.
    """

    def __init__(self, terms, m: int, W: np.ndarray, shift: np.ndarray, scale: np.ndarray, low, high):
        self.terms, self.m = terms, m
        self.W, self.shift, self.scale = W, shift, scale
        # The action bounds as float64 once (gymnasium gives float32): the clip then casts
        # nothing per decision; float32 -> float64 is exact, so every action is the same.
        self.low, self.high = np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64)

    @classmethod
    def of_champion(cls, champion: dict, terms, env) -> "LinearPolicy":
        """The decision of a stored champion (its W and frozen normalizer) on ``env``."""
        W = np.asarray(champion["W"], dtype=np.float64)
        frozen = ars.Normalizer.from_dict(champion["normalizer"]).frozen()
        return cls(terms, W.shape[1], W, frozen.shift, frozen.scale, env.action_space.low, env.action_space.high)

    def features(self, state: dict, t: int) -> np.ndarray:
        if self.terms is None:
            return to_vector(state)
        x = _as_terms(self.terms(state, t), self.m)
        if isinstance(x, str):
            raise ValueError(x)
        return x

    def act(self, x: np.ndarray) -> np.ndarray:
        return np.minimum(np.maximum(self.W @ ((x - self.shift) / self.scale), self.low), self.high)

    def __call__(self, state: dict, t: int) -> np.ndarray:
        return self.act(self.features(state, t))


def play_episode(env, policy: LinearPolicy, seed: int, *, reward_shift: float = 0.0, collect: bool = False,
                 keep_states: bool = False) -> dict:
    """One episode of ``policy`` on ``env`` in this process (a contained child): c2c's one continuous loop.

    Returns the return (each reward minus ``reward_shift``), the steps, the feature
    rows when ``collect`` (for the normalizer), the visited ``(state, t)`` pairs when
    ``keep_states``, the error that ended it (None if it ran to its end) and the last info.
    """
    rows: list[np.ndarray] = []
    visited: list[tuple[dict, int]] = []
    total, steps, error = 0.0, 0, None
    state, info = env.reset(seed=seed)
    try:
        done = False
        while not done:
            if keep_states:
                visited.append((state, steps))
            x = policy.features(state, steps)
            if collect:
                rows.append(x)
            state, reward, terminated, truncated, info = env.step(policy.act(x))
            total += reward - reward_shift
            steps += 1
            done = terminated or truncated
    except (Exception, sandbox.TimeUp) as e:
        error = _ended_by(e, steps)
    return {"ret": total, "steps": steps, "rows": rows, "states": visited, "error": error, "info": info}


def _ended_by(e: BaseException, steps: int) -> str:
    return sandbox.bound(f"{type(e).__name__} at tick {steps}: {sandbox.message_of(e)}")


def _play_child(env, source: str | None, m: int, rollout: ars.Rollout) -> dict:
    """Runs in the contained child: the episode, returned as JSON (floats round-trip exactly)."""
    W = rollout.W
    try:
        terms = program.load(source, "terms", 2).fn if source is not None else None
    except (Exception, sandbox.TimeUp) as e:      # the map did not load: no step is played
        _, info = env.reset(seed=rollout.seed)
        ep = {"ret": 0.0, "steps": 0, "rows": [], "error": _ended_by(e, 0), "info": info}
    else:
        policy = LinearPolicy(terms, m, W, rollout.normalizer.shift, rollout.normalizer.scale,
                              env.action_space.low, env.action_space.high)
        ep = play_episode(env, policy, rollout.seed, reward_shift=rollout.reward_shift, collect=rollout.collect)
    stats = None
    if rollout.collect:
        rows = ep["rows"]
        st = ars.Stats.of(np.array(rows) if rows else np.zeros((0, W.shape[1])))
        stats = {"n": st.n, "mean": st.mean.tolist(), "S": st.S.tolist(), "varied": st.varied.tolist()}
    return {"ret": float(ep["ret"]), "steps": ep["steps"], "stats": stats, "error": ep["error"],
            "displacement": ep["info"].get("x_displacement")}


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
