"""The measurement: timing a callable on states by the paper's protocol, and one row of the table.

``time_per_state`` times ``policy(state)`` ``repeats`` times per state with
``perf_counter_ns`` and keeps the median; ``summarize`` gives the median and the
5th/95th percentiles across states. LLM-written programs are timed only in a
contained child of their own (``time_program``, ``timed_contained``); ``measure``
times trusted code (the PPO networks) here.
"""
from __future__ import annotations

import statistics
import time
from typing import Any, Callable, Sequence

DEFAULT_STATES = 300
DEFAULT_REPEATS = 5


def time_per_state(policy: Callable[[Any], Any], states: Sequence[Any], repeats: int = DEFAULT_REPEATS,
                   clock: Callable[[], int] = time.perf_counter_ns) -> list[float]:
    """The median of ``repeats`` timings of ``policy(state)`` for each state, in nanoseconds."""
    if repeats < 1:
        raise ValueError("repeats must be at least 1")
    medians = []
    for state in states:
        times = []
        for _ in range(repeats):
            t0 = clock()
            policy(state)
            times.append(clock() - t0)
        medians.append(statistics.median(times))
    return medians


def summarize(per_state_ns: Sequence[float]) -> dict:
    """Median, 5th and 95th percentile (linear interpolation) across states, in seconds."""
    import numpy as np
    if not per_state_ns:
        raise ValueError("no states were timed")
    x = np.asarray(per_state_ns, dtype=np.float64) / 1e9
    return {"median_s": float(np.median(x)), "p5_s": float(np.percentile(x, 5)),
            "p95_s": float(np.percentile(x, 95))}


def measure(name: str, policy: Callable[[Any], Any], states: Sequence[Any], repeats: int = DEFAULT_REPEATS,
            *, kind: str = "controller", note: str = "", clock: Callable[[], int] = time.perf_counter_ns) -> dict:
    """One measured row of the table, timed here (trusted code only: PPO networks)."""
    return row(name, time_per_state(policy, states, repeats, clock), repeats, kind=kind, note=note)


def row(name: str, per_state_ns: Sequence[float], repeats: int, *, kind: str = "controller", note: str = "") -> dict:
    """One measured row from its per-state medians."""
    return {"name": name, "kind": kind, "source": "measured", "states": len(per_state_ns), "repeats": repeats,
            **summarize(per_state_ns), "note": note}


def skipped(name: str, kind: str, why: str) -> dict:
    return {"name": name, "kind": kind, "source": "skipped", "states": 0, "repeats": 0,
            "median_s": None, "p5_s": None, "p95_s": None, "note": why}


def evenly(items: list, n: int) -> list:
    """At most ``n`` items, evenly spread over ``items``."""
    if len(items) <= n:
        return list(items)
    return [items[i * len(items) // n] for i in range(n)]


TIMING_LIMIT_S = 600.0        # one program's timings, in its contained child


def _time_program(source: str, entry: str, args: list, repeats: int, conventions: str = "c2c") -> list[float]:
    """Runs in a contained child: load the program, time it on every argument tuple.

    A policy finds the object API of ``conventions`` in scope, as when it played.
    """
    from c2c import program
    from c2c.schema import objects_for
    extras = {"objects": objects_for(conventions)} if entry == "policy" else None
    fn = program.load(source, entry, extras=extras).fn
    if entry == "policy":
        return time_per_state(fn, [a[0] for a in args], repeats)
    return time_per_state(lambda a: fn(a[0], a[1]), args, repeats)


def timed_contained(target: Callable[..., list], *args: Any) -> list[float]:
    """Per-state medians measured by ``target(*args)`` in a contained child (the program runs there only)."""
    from c2c import sandbox
    outcome = sandbox.run(target, *args, limits=sandbox.Limits(time_s=TIMING_LIMIT_S))
    if not outcome.ok:
        raise RuntimeError(f"the program could not be timed in its contained child: {outcome.error}")
    return outcome.value


def time_program(source: str, entry: str, args: Sequence[Sequence], repeats: int = DEFAULT_REPEATS,
                 conventions: str = "c2c") -> list[float]:
    """``source``'s ``entry`` timed on each argument tuple, in a contained child."""
    return timed_contained(_time_program, source, entry, [list(a) for a in args], repeats, conventions)
