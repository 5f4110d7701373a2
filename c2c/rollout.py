"""Play one episode of a discrete policy, keeping the evidence the method feeds back.

Every decision calls ``policy(state)`` on the current real state. If it raises,
or returns something that is not one of the env's action names, the runner
plays the fallback action and records the failure (message, first tick,
count). :func:`play_contained` runs the whole episode in a sandboxed child
(:mod:`c2c.sandbox`) so that a policy that loops, recurses or allocates without
end only ends its own episode.
"""
from __future__ import annotations

import time
from collections import deque
from typing import Any, Callable

from c2c import sandbox

RECORD_VERSION = 2             # bump when the episode record changes: memoised episodes are keyed by it
LAST_TRANSITIONS = 40          # rows kept for the feedback table (reference-facts section 4)
SLOW_DECISION_S = 1.0          # a single decision slower than this ends the episode


def copy_state(state: dict) -> dict:
    """A copy deep enough that a policy mutating its state cannot change the record."""
    out = {}
    for k, v in state.items():
        if isinstance(v, list):
            out[k] = [list(e) if isinstance(e, list) else e for e in v]
        else:
            out[k] = v
    return out


class _Errors:
    """Distinct failure messages with their first tick and count."""

    def __init__(self):
        self.by_message: dict[str, dict] = {}

    def add(self, tick: int, kind: str, message: str) -> None:
        e = self.by_message.get(message)
        if e is None:
            self.by_message[message] = {"kind": kind, "message": message, "first_tick": tick, "count": 1}
        else:
            e["count"] += 1

    def to_list(self) -> list[dict]:
        return list(self.by_message.values())


def play_episode(policy: Callable[[dict], Any], env, *, seed: int | None, fallback: str,
                 keep_last: int = LAST_TRANSITIONS, keep_states: int = 0) -> dict:
    """Play one episode in this process and return its JSON-able record.

    ``keep_states`` > 0 also keeps up to that many visited states, evenly spread
    (for latency measurements on states the policy itself visits).
    """
    names = env.action_space.names
    valid = frozenset(names)
    if fallback not in valid:
        raise ValueError(f"fallback {fallback!r} is not an action of this env ({', '.join(names)})")
    errors = _Errors()
    last: deque = deque(maxlen=keep_last)
    visited: list[dict] = []
    stride = 1
    fallbacks = ticks = 0
    total_reward = 0.0
    state, info = env.reset(seed=seed)
    terminated = truncated = False
    stopped: dict | None = None
    start = time.perf_counter()
    try:
        while not (terminated or truncated):
            before = copy_state(state)
            raised = False
            t0 = time.perf_counter()
            try:
                action = policy(state)
            except MemoryError:
                raise
            except Exception as e:  # the policy's failure is evidence, not a crash of the run
                raised = True
                errors.add(ticks, "exception", f"{type(e).__name__}: {e}")
            dt = time.perf_counter() - t0
            if dt > SLOW_DECISION_S:
                stopped = {"kind": "slow", "message": f"one decision took {dt:.2f} s at tick {ticks} "
                                                      f"(limit {SLOW_DECISION_S:g} s)"}
                break
            if raised or type(action) is not str or action not in valid:
                if not raised:
                    errors.add(ticks, "invalid_action", f"returned {_show(action)}, not one of: {', '.join(names)}")
                action = fallback
                fallbacks += 1
            state, reward, terminated, truncated, info = env.step(action)
            ticks += 1
            total_reward += reward
            last.append({"tick": ticks - 1, "state": before, "action": action, "reward": reward,
                         "score": _score(state), "terminated": terminated, "truncated": truncated,
                         "won": bool(state.get("won", False)), "lost": bool(state.get("lost", False))})
            if keep_states and ticks % stride == 0:
                visited.append(before)
                if len(visited) >= 2 * keep_states:   # keep an even spread over the episode
                    visited = visited[::2]
                    stride *= 2
    except sandbox.TimeUp as e:
        stopped = {"kind": "timeout", "message": f"{e} at tick {ticks}"}
    except MemoryError:
        stopped = {"kind": "memory", "message": f"memory limit reached at tick {ticks}"}
    wall = time.perf_counter() - start
    if len(visited) > keep_states:
        visited = [visited[i * len(visited) // keep_states] for i in range(keep_states)]
    return {"seed": seed, "score": _score(state), "return": total_reward, "ticks": ticks,
            "env_steps": ticks, "terminated": bool(terminated), "truncated": bool(truncated),
            "won": bool(state.get("won", False)), "lost": bool(state.get("lost", False)),
            "end": info.get("end"), "errors": errors.to_list(), "fallbacks": fallbacks, "stopped": stopped,
            "last": list(last), "states": visited, "wall_s": wall}


def _show(value: Any) -> str:
    try:
        text = repr(value)
    except Exception:
        text = "<unprintable>"
    return f"{text[:60]} ({type(value).__name__})"


def _score(state: dict) -> float:
    s = state.get("score")
    if isinstance(s, list) and s:
        return s[0]
    return 0



def _play_in_child(program_source: str, env_factory: Callable[[], Any], seed, fallback, keep_last, keep_states):
    from c2c import program
    policy = program.load(program_source, "policy")
    env = env_factory()
    return play_episode(policy, env, seed=seed, fallback=fallback, keep_last=keep_last,
                        keep_states=keep_states)


def play_contained(program_source: str, env_factory: Callable[[], Any], *, seed: int | None,
                   fallback: str, limits: sandbox.Limits = sandbox.Limits(),
                   keep_last: int = LAST_TRANSITIONS, keep_states: int = 0) -> dict:
    """Play one episode of ``program_source`` in a sandboxed child; always returns a record.

    ``env_factory`` makes the env in the child (an env made in the parent and
    captured by the factory is copied by the fork; the parent's is untouched).
    An episode the sandbox had to stop has ``stopped`` set and as much of the
    record as the child could return.
    """
    outcome = sandbox.run(_play_in_child, program_source, env_factory, seed, fallback,
                          keep_last, keep_states, limits=limits)
    if outcome.ok:
        return outcome.value
    return {"seed": seed, "score": None, "return": None, "ticks": None, "env_steps": None,
            "terminated": False, "truncated": False, "won": False, "lost": False, "errors": [],
            "fallbacks": None, "stopped": {"kind": outcome.status, "message": outcome.error},
            "last": [], "states": [], "wall_s": outcome.elapsed_s}
