"""Step 2 of a continuous run: checking a feature map the model wrote.

A map is usable when it loads (:func:`c2c.program.check`), reads only names the
observation has, and returns m finite floats on every state of its own sample.
The map runs on those states in a sandboxed child (:func:`c2c.sandbox.run`),
with a state that notes every absent name it is asked for.
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from c2c import program, sandbox
from c2c.continuous.config import TERMS, VALIDATE_TIME_S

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
    # x . x is finite only if every value is (one BLAS call, a quarter of np.isfinite(x).all());
    # when it is not (a non-finite value, or an overflow of large ones) each value is looked at
    if not math.isfinite(x.dot(x)) and not np.isfinite(x).all():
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
