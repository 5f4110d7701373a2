"""Environments in one object-level schema, made by name.

Every environment is a real ``gymnasium.Env``. Discrete games take action
*names* (``"flap"``, ``"up"``) and return state dicts in the schema described in
:mod:`c2c.schema`; MuJoCo tasks return dicts of named one-element lists and take
``Box`` actions. ``make(name, **options)`` builds one; ``specs()`` lists them.

Each family module registers its names on import, cheaply: heavy libraries
(ocatari, mujoco) are imported only when an environment is made.
"""
from __future__ import annotations

import difflib
import importlib
from dataclasses import dataclass, field
from typing import Any, Callable

import gymnasium as gym


@dataclass(frozen=True)
class EnvSpec:
    """What ``c2c envs`` shows about one environment name."""

    name: str
    family: str                      # "flappy", "atari" or "mujoco"
    summary: str
    actions: tuple[str, ...]         # action names; for continuous tasks a one-line description
    options: dict[str, str]          # option name -> "meaning (default ...)"
    factory: Callable[..., gym.Env] = field(repr=False, compare=False)
    variants: tuple[str, ...] = ()


_REGISTRY: dict[str, EnvSpec] = {}
# Families that can make names they did not register (any OCAtari game by name).
_FALLBACKS: list[Callable[[str], EnvSpec | None]] = []


def register(spec: EnvSpec) -> None:
    if spec.name in _REGISTRY:
        raise ValueError(f"environment name {spec.name!r} is registered twice")
    _REGISTRY[spec.name] = spec


def register_fallback(resolver: Callable[[str], EnvSpec | None]) -> None:
    _FALLBACKS.append(resolver)


FAMILIES = ("flappy", "atari", "mujoco")


def _load_families() -> None:
    # Imported on first use, not at module top: each family registers its names
    # cheaply, and heavy libraries load only when an env is made.
    for family in FAMILIES:
        importlib.import_module(f"c2c.envs.{family}")


def spec(name: str) -> EnvSpec:
    _load_families()
    key = name.lower()
    if key in _REGISTRY:
        return _REGISTRY[key]
    for resolve in _FALLBACKS:
        found = resolve(key)
        if found is not None:
            return found
    close = difflib.get_close_matches(key, list(_REGISTRY), n=3)
    hint = f" Did you mean {', '.join(close)}?" if close else ""
    raise KeyError(
        f"unknown environment {name!r}.{hint} `c2c envs` lists every name; "
        f"known: {', '.join(sorted(_REGISTRY))}."
    )


def specs() -> list[EnvSpec]:
    _load_families()
    return [_REGISTRY[k] for k in sorted(_REGISTRY, key=lambda n: (_REGISTRY[n].family, n))]


def make(name: str, **options: Any) -> gym.Env:
    """Build environment ``name`` with family-specific ``options``.

    Unknown options raise a ``TypeError`` that lists the valid ones.
    """
    s = spec(name)
    unknown = sorted(set(options) - set(s.options))
    if unknown:
        raise TypeError(
            f"{s.name} has no option(s) {', '.join(unknown)}; "
            f"its options are: {', '.join(sorted(s.options)) or '(none)'}"
        )
    return s.factory(**options)
