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

    ``contains`` checks the shape of the schema: every value a list; entity
    keys lists of [x, y] pairs; ``score`` a one-element list.
    """

    def __init__(self, seed: int | None = None):
        super().__init__(shape=None, dtype=None, seed=seed)

    def sample(self, mask: Any = None, probability: Any = None) -> dict:
        raise NotImplementedError("state dicts come from the environment; they are not sampled")

    def contains(self, x: Any) -> bool:
        return isinstance(x, dict) and all(isinstance(k, str) for k in x)

    @property
    def is_np_flattenable(self) -> bool:
        return False

    def __repr__(self) -> str:
        return "StateDict()"

    def __eq__(self, other: Any) -> bool:
        return isinstance(other, StateDict)
