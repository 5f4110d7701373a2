"""Continuous champions: one test episode of a stored champion, and its whole decision timed on its states.

The decision is ``clip(W @ normalize(phi(o, t)))`` (or the raw-observation
linear baseline's); the episode is played and the decision timed, each in a
contained child, through the fit's own episode loop and decision
(:func:`c2c.continuous.fitting.play_episode`, :class:`~c2c.continuous.fitting.LinearPolicy`).
"""
from __future__ import annotations

from pathlib import Path

from c2c.latency.timing import DEFAULT_REPEATS, DEFAULT_STATES, evenly, time_per_state, timed_contained


def _loaded_terms(champion: dict):
    from c2c import program
    return program.load(champion["source"], "terms", 2).fn if champion["source"] is not None else None


def _continuous_episode(champion: dict, env, seed: int, states: int) -> list:
    """Runs in a contained child: one episode of the stored champion, ``states`` (state, t) pairs kept."""
    from c2c.continuous.fitting import LinearPolicy, play_episode
    policy = LinearPolicy.of_champion(champion, _loaded_terms(champion), env)
    ep = play_episode(env, policy, seed, keep_states=True)
    if ep["error"]:
        raise RuntimeError(f"the episode ended early: {ep['error']}")
    return evenly(ep["states"], states)         # (state, t) pairs; they cross back as JSON lists


def _time_linear(champion: dict, env, states: list, repeats: int) -> list[float]:
    """Runs in a contained child: the whole decision ``clip(W @ normalize(phi(o, t)))`` timed on ``states``,
    as the fit and the test episodes take it (:class:`c2c.continuous.fitting.LinearPolicy`)."""
    from c2c.continuous.fitting import LinearPolicy
    decide = LinearPolicy.of_champion(champion, _loaded_terms(champion), env)
    return time_per_state(lambda item: decide(item[0], item[1]), states, repeats)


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
