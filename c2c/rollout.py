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
from dataclasses import dataclass, field
from typing import Any, Callable

from c2c import sandbox

RECORD_VERSION = 3             # bump when the episode record changes: memoised episodes are keyed by it
LAST_TRANSITIONS = 40          # rows kept for the feedback table (reference-facts section 4)


def copy_state(state: dict) -> dict:
    """A copy deep enough that a policy mutating its state cannot change the record."""
    out = {}
    for k, v in state.items():
        if isinstance(v, list):
            out[k] = [list(e) if isinstance(e, list) else e for e in v]
        else:
            out[k] = v
    return out


MAX_DISTINCT_ERRORS = 5        # distinct failure messages kept in full per episode; the rest are counted


class _Errors:
    """Distinct failure messages with their first tick and count, bounded in number and size."""

    def __init__(self):
        self.by_message: dict[str, dict] = {}
        self.more: dict | None = None

    def add(self, tick: int, kind: str, message: str) -> None:
        e = self.by_message.get(message)
        if e is not None:
            e["count"] += 1
        elif len(self.by_message) < MAX_DISTINCT_ERRORS:
            self.by_message[message] = {"kind": kind, "message": sandbox.bound(message), "first_tick": tick,
                                        "count": 1}
        elif self.more is None:
            self.more = {"kind": "more", "message": None, "first_tick": tick, "count": 1, "distinct": {message}}
        else:
            self.more["count"] += 1
            if len(self.more["distinct"]) < 10_000:
                self.more["distinct"].add(message)

    def to_list(self) -> list[dict]:
        out = list(self.by_message.values())
        if self.more is not None:
            n = len(self.more["distinct"])
            out.append({"kind": "more", "first_tick": self.more["first_tick"], "count": self.more["count"],
                        "message": f"{n}{'+' if n >= 10_000 else ''} other distinct message(s), not shown"})
        return out


@dataclass(frozen=True)
class Episode:
    """One episode of a discrete program: what every loop, feedback and record reads.

    Built in one place, :func:`play_episode` (or :meth:`stopped_before_play` for an
    episode the sandbox ended before it could report one). An episode the sandbox
    killed or that crashed is an episode too: ``stopped`` (``{"kind", "message"}``)
    says why, and what could not be measured is None. :meth:`to_dict` is its JSON
    form (keys ``return`` and ``env_steps`` included), :meth:`from_dict` reads it back.
    """

    seed: int | None
    score: float | None = None
    total_return: float | None = None     # "return" in JSON (a keyword in Python)
    ticks: int | None = None
    terminated: bool = False
    truncated: bool = False
    won: bool = False
    lost: bool = False
    end: str | None = None                # the env's info["end"]
    errors: list[dict] = field(default_factory=list)
    fallbacks: int | None = None
    stopped: dict | None = None
    last: list[dict] = field(default_factory=list)     # the last transitions, for the feedback
    states: list[dict] = field(default_factory=list)   # visited states kept on request (latency)
    wall_s: float = 0.0

    def __post_init__(self):
        if self.stopped is not None:
            object.__setattr__(self, "stopped", {"kind": self.stopped["kind"],
                                                 "message": sandbox.bound(str(self.stopped["message"]))})
        for name in ("terminated", "truncated", "won", "lost"):
            object.__setattr__(self, name, bool(getattr(self, name)))

    @property
    def env_steps(self) -> int | None:
        """Env steps the episode took (one per decision)."""
        return self.ticks

    @classmethod
    def stopped_before_play(cls, seed: int | None, kind: str, message: str, wall_s: float = 0.0) -> "Episode":
        return cls(seed=seed, stopped={"kind": kind, "message": message}, wall_s=wall_s)

    def to_dict(self) -> dict:
        return {"seed": self.seed, "score": self.score, "return": self.total_return, "ticks": self.ticks,
                "env_steps": self.ticks, "terminated": self.terminated, "truncated": self.truncated,
                "won": self.won, "lost": self.lost, "end": self.end, "errors": self.errors,
                "fallbacks": self.fallbacks, "stopped": self.stopped, "last": self.last, "states": self.states,
                "wall_s": self.wall_s}

    @classmethod
    def from_dict(cls, d: dict) -> "Episode":
        return cls(seed=d["seed"], score=d["score"], total_return=d["return"], ticks=d["ticks"],
                   terminated=d["terminated"], truncated=d["truncated"], won=d["won"], lost=d["lost"],
                   end=d["end"], errors=d["errors"], fallbacks=d["fallbacks"], stopped=d["stopped"],
                   last=d["last"], states=d.get("states", []), wall_s=d["wall_s"])


def play_episode(policy: Callable[[dict], Any], env, *, seed: int | None, fallback: str,
                 keep_last: int = LAST_TRANSITIONS, keep_states: int = 0,
                 before_decision: Callable[[int, dict], bool] | None = None) -> Episode:
    """Play one episode in this process and return its :class:`Episode`: c2c's one discrete episode loop.

    Runs inside a contained child (:func:`play_contained`), where the sandbox's
    watchdog ends a decision that runs longer than ``Limits.decision_s``.
    ``keep_last`` transitions are kept for the feedback (0: none, and no state is
    copied). ``keep_states`` > 0 also keeps up to that many visited states, evenly
    spread (for latency measurements on states the policy itself visits).
    ``before_decision(tick, state)``, if given, is called before each decision (to
    render a frame, say); when it returns True the episode ends there, neither
    terminated nor truncated.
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
    watch = sandbox.WATCH
    start = time.perf_counter()
    try:
        if getattr(env.unwrapped, "probe_before_episode", False):
            _probe(policy, state, watch)
        copying = keep_last > 0 or keep_states > 0
        while not (terminated or truncated):
            if before_decision is not None and before_decision(ticks, state):
                break
            before = copy_state(state) if copying else None
            raised = False
            t0 = watch.since = time.monotonic()
            try:
                action = policy(state)
            except MemoryError:
                raise
            except Exception as e:  # the policy's failure is evidence, not a crash of the run
                raised = True
                errors.add(ticks, "exception", sandbox.describe(e))
            watch.since = 0.0
            dt = time.monotonic() - t0
            if dt > watch.decision_s:    # one the watchdog could not interrupt (a long C call)
                stopped = {"kind": "slow", "message": f"one decision took {dt:.2f} s at tick {ticks} "
                                                      f"(limit {watch.decision_s:g} s)"}
                break
            if raised or type(action) is not str or action not in valid:
                if not raised:
                    errors.add(ticks, "invalid_action", f"returned {_show(action)}, not one of: {', '.join(names)}")
                action = fallback
                fallbacks += 1
            state, reward, terminated, truncated, info = env.step(action)
            ticks += 1
            total_reward += reward
            if keep_last:
                last.append({"tick": ticks - 1, "state": before, "action": action, "reward": reward,
                             "score": _score(state), "terminated": terminated, "truncated": truncated,
                             "won": bool(state.get("won", False)), "lost": bool(state.get("lost", False))})
            if keep_states and ticks % stride == 0:
                visited.append(before)
                if len(visited) >= 2 * keep_states:   # keep an even spread over the episode
                    visited = visited[::2]
                    stride *= 2
    except sandbox.DecisionTimeUp as e:
        stopped = {"kind": "slow", "message": f"{e} at tick {ticks}"}
    except sandbox.TimeUp as e:
        stopped = {"kind": "timeout", "message": f"{e} at tick {ticks}"}
    except MemoryError:
        stopped = {"kind": "memory", "message": f"memory limit reached at tick {ticks}"}
    finally:
        watch.since = 0.0
    wall = time.perf_counter() - start
    if len(visited) > keep_states:
        visited = [visited[i * len(visited) // keep_states] for i in range(keep_states)]
    # The env's own score where it reports one (under the reference conventions, Pong's state
    # holds own points only, its score is own minus the opponent's).
    score = info["score"] if "score" in info else _score(state)
    return Episode(seed=seed, score=score, total_return=total_reward, ticks=ticks, terminated=terminated,
                   truncated=truncated, won=state.get("won", False), lost=state.get("lost", False),
                   end=info.get("end"), errors=errors.to_list(), fallbacks=fallbacks, stopped=stopped,
                   last=list(last), states=visited, wall_s=wall)


def _probe(policy: Callable[[dict], Any], state: dict, watch) -> None:
    """Call the policy once on a copy of the reset state, as the reference's runner did before an episode.

    Only a program that keeps state between calls can tell. Its action and any
    exception it raises are discarded (the reference's handling of a failing probe
    is not documented); the decision watchdog applies as to any decision.
    """
    watch.since = time.monotonic()
    try:
        policy(copy_state(state))
    except MemoryError:
        raise
    except Exception:
        pass
    finally:
        watch.since = 0.0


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



def _play_in_child(program_source: str, env, seed, fallback, keep_last, keep_states) -> dict:
    """Runs in the contained child; the episode crosses back as JSON (:meth:`Episode.to_dict`)."""
    from c2c import program
    try:
        policy = program.load(program_source, "policy", extras=program.policy_extras(env))
    except program.ProgramError as e:
        return Episode.stopped_before_play(seed, "error", f"ProgramError: {e}").to_dict()
    return play_episode(policy, env, seed=seed, fallback=fallback, keep_last=keep_last,
                        keep_states=keep_states).to_dict()


def play_contained(program_source: str, env_factory: Callable[[], Any], *, seed: int | None,
                   fallback: str, limits: sandbox.Limits = sandbox.Limits(),
                   keep_last: int = LAST_TRANSITIONS, keep_states: int = 0) -> Episode:
    """Play one episode of ``program_source`` in a fresh contained child; always returns an :class:`Episode`.

    ``env_factory`` is called here; the child plays a copy of the env (the fork
    copies it), so the caller's env is untouched and can serve the next episode.
    An episode the sandbox had to stop has ``stopped`` set and as much of the
    record as the child could return.
    """
    env = env_factory()
    outcome = sandbox.run(_play_in_child, program_source, env, seed, fallback, keep_last, keep_states,
                          limits=limits)
    if outcome.ok:
        return Episode.from_dict(outcome.value)
    return Episode.stopped_before_play(seed, outcome.status, outcome.error, outcome.elapsed_s)
