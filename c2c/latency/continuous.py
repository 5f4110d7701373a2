"""Continuous champions: one test episode of a stored champion, and its whole decision timed on its states.

The decision is ``clip(W @ normalize(phi(o, t)))`` (or the raw-observation
linear baseline's); the episode is played and the decision timed, each in a
contained child. This module keeps its own episode loop (``_continuous_episode``,
``linear_policy``) rather than :mod:`c2c.continuous`'s rollouts.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from c2c.latency.timing import DEFAULT_REPEATS, DEFAULT_STATES, evenly, time_per_state, timed_contained


def _loaded_terms(champion: dict):
    from c2c import program
    return program.load(champion["source"], "terms", 2).fn if champion["source"] is not None else None


def _continuous_episode(champion: dict, env, seed: int, states: int) -> list:
    """Runs in a contained child: one episode of the stored champion, ``states`` (state, t) pairs kept."""
    policy = linear_policy(champion, _loaded_terms(champion), env)
    state, _ = env.reset(seed=seed)
    visited, t, done = [], 0, False
    while not done:
        visited.append([state, t])
        state, _, terminated, truncated, _ = env.step(policy((state, t)))
        t, done = t + 1, terminated or truncated
    return evenly(visited, states)


def _time_linear(champion: dict, env, states: list, repeats: int) -> list[float]:
    """Runs in a contained child: the whole decision ``clip(W @ normalize(phi(o, t)))`` timed on ``states``."""
    return time_per_state(linear_policy(champion, _loaded_terms(champion), env), states, repeats)


def linear_policy(champion: dict, terms: Callable | None, env) -> Callable[[tuple], Any]:
    """``(state, t) -> clip(W @ normalize(phi(state, t)), low, high)``; ``terms`` None: phi is the raw observation."""
    import numpy as np
    from c2c import ars
    from c2c.envs.mujoco import to_vector
    W = np.asarray(champion["W"], dtype=np.float64)
    frozen = ars.Normalizer.from_dict(champion["normalizer"]).frozen()
    shift, scale = frozen.shift, frozen.scale
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)

    def policy(item):
        state, t = item
        x = to_vector(state) if terms is None else np.asarray(terms(state, t), dtype=np.float64)
        return np.minimum(np.maximum(W @ ((x - shift) / scale), low), high)
    return policy


def continuous_champion(path: str | Path, states: int = DEFAULT_STATES) -> dict:
    """A stored champion, its env and the states of its first test episode (played in the sandbox)."""
    from c2c import sandbox
    from c2c.continuous import TEST_SEEDS, load_champion, make_env
    champion = load_champion(path)
    seed = (champion.get("test") or {}).get("seeds", TEST_SEEDS)[0]
    env = make_env(champion["task"], champion.get("env_options"))
    outcome = sandbox.run(_continuous_episode, champion, env, seed, states, limits=sandbox.Limits(time_s=120.0))
    if not outcome.ok:
        raise RuntimeError(f"{path}: the champion's episode failed: {outcome.error}")
    visited = [(s, t) for s, t in outcome.value]
    kind = "feature map" if champion["source"] is not None else "raw-observation linear"
    return {"task": champion["task"], "file": str(path), "kind": kind, "label": champion.get("label", ""),
            "source": champion["source"], "champion": champion, "env": env, "states": visited}


def time_champion(ch: dict, repeats: int = DEFAULT_REPEATS) -> list[float]:
    """The stored champion's whole decision timed on its states, in a contained child."""
    return timed_contained(_time_linear, ch["champion"], ch["env"], ch["states"], repeats)
