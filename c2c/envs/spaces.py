"""Gymnasium spaces for c2c's named actions and state-dict observations."""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium import spaces


class ActionNames(spaces.Space):
    """A finite set of action names, e.g. ``("noop", "up", "down")``."""

    def __init__(self, names: Sequence[str], seed: int | None = None):
        self.names = tuple(names)
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"duplicate action names in {self.names}")
        super().__init__(shape=None, dtype=None, seed=seed)

    def sample(self, mask: Any = None, probability: Any = None) -> str:
        return self.names[int(self.np_random.integers(len(self.names)))]

    def contains(self, x: Any) -> bool:
        return isinstance(x, str) and x in self.names

    @property
    def is_np_flattenable(self) -> bool:
        return False

    def __len__(self) -> int:
        return len(self.names)

    def __repr__(self) -> str:
        return f"ActionNames({', '.join(self.names)})"

    def __eq__(self, other: Any) -> bool:
        return isinstance(other, ActionNames) and other.names == self.names

    def check(self, action: Any) -> str:
        """Return ``action`` if it is a valid name, else raise a ``ValueError`` listing the valid ones."""
        if isinstance(action, str) and action in self.names:
            return action
        raise ValueError(
            f"invalid action {action!r}; valid actions are: {', '.join(self.names)}"
        )


class StateDict(spaces.Space):
    """Observations that are state dicts (see :mod:`c2c.schema`).

    ``contains`` checks the shape of the schema: string keys; ``won`` and ``lost``
    bools; ``score`` (and ``<name>_score``, as the reference's Pong adds) a
    one-element list of a number; ``<entity>``, ``<entity>_size`` and
    ``<entity>_velocity`` lists of [a, b] pairs of numbers; ``<entity>_orientation``
    a list of numbers. Numbers are ints or floats, not bools.
    """

    def __init__(self, seed: int | None = None):
        super().__init__(shape=None, dtype=None, seed=seed)

    def sample(self, mask: Any = None, probability: Any = None) -> dict:
        raise NotImplementedError("state dicts come from the environment; they are not sampled")

    def contains(self, x: Any) -> bool:
        if not isinstance(x, dict):
            return False
        for key, value in x.items():
            if not isinstance(key, str):
                return False
            if key in ("won", "lost"):
                ok = isinstance(value, bool)
            elif key == "score" or key.endswith("_score"):
                ok = isinstance(value, list) and len(value) == 1 and _number(value[0])
            elif key.endswith("_orientation"):
                ok = isinstance(value, list) and all(_number(v) for v in value)
            else:
                ok = isinstance(value, list) and all(
                    isinstance(v, (list, tuple)) and len(v) == 2 and _number(v[0]) and _number(v[1])
                    for v in value)
            if not ok:
                return False
        return True

    @property
    def is_np_flattenable(self) -> bool:
        return False

    def __repr__(self) -> str:
        return "StateDict()"

    def __eq__(self, other: Any) -> bool:
        return isinstance(other, StateDict)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
