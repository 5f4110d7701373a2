"""Environments in one object-level schema, made by name.

Every environment is a real ``gymnasium.Env``. Discrete games take action
*names* (``"flap"``, ``"up"``) and return state dicts in the schema described in
:mod:`c2c.schema`; MuJoCo tasks return dicts of named one-element lists and take
``Box`` actions. ``make(name, **options)`` builds one; ``specs()`` lists them.

Each family module registers its names on import, cheaply: heavy libraries
(ocatari, mujoco) are imported only when an environment is made. Every name is
also a Gymnasium id, ``c2c/<name>-v0``: after ``import c2c.envs``,
``gymnasium.make("c2c/flappy-v0")`` builds the same env as ``make("flappy")``
(no wrappers: c2c's envs keep their own episode caps), and ``env.spec`` is set
either way.

Deviation from Gymnasium's convention: ``reset(seed=None)`` does not leave the
random state alone. Every c2c env starts the same episode on it (Atari reseeds
ALE with 42, Flappy Bird uses its ``pipe_seed``), because the paper's protocol
replays one fixed episode; pass ``seed=None`` as an Atari option to keep ALE's
state instead.
"""
from __future__ import annotations

import dataclasses
import difflib
import importlib
from dataclasses import dataclass, field
from functools import partial
from types import MappingProxyType
from typing import Any, Callable, Mapping

import gymnasium as gym

from c2c.errors import BadOption, BadValue, C2CError, UnknownName


GENERIC_MISSION = "Play the game as the player and get the highest score you can."
#: Why an episode ended (the env's ``info["end"]``), in the words the model reads: every family's own.
CAP_WORDS = MappingProxyType({"cap": "reached the episode cap"})


@dataclass(frozen=True)
class GameFacts:
    """What the discrete-revision prompts and feedback say about a game, and its fallback action.

    ``mission`` is the prompt's mission line; ``player`` the entity whose contacts
    the transition table notes, minus the categories in ``ignore_contacts``;
    ``fallback`` the action the runner plays when the policy fails; ``end_words``
    maps each ``info["end"]`` reason of the env to the words the feedback uses
    (a reason not in it is told as won / lost / ended).
    """

    mission: str = GENERIC_MISSION
    player: str | None = "player"
    fallback: str = "noop"
    ignore_contacts: tuple[str, ...] = ()
    end_words: Mapping[str, str] = field(default_factory=lambda: CAP_WORDS)


def end_words(own: Mapping[str, str]) -> Mapping[str, str]:
    """:data:`CAP_WORDS` and a family's own end reasons, read-only."""
    return MappingProxyType({**CAP_WORDS, **own})


@dataclass(frozen=True)
class EnvSpec:
    """What ``c2c envs`` shows about one environment name, and the facts its runs use."""

    name: str
    family: str                      # "flappy", "atari" or "mujoco"
    summary: str
    actions: tuple[str, ...]         # action names; for continuous tasks a one-line description
    options: dict[str, str]          # option name -> "meaning (default ...)"
    factory: Callable[..., gym.Env] = field(repr=False, compare=False)
    variants: tuple[str, ...] = ()
    facts: GameFacts | None = None   # discrete games only: mission, player, fallback, end words


_REGISTRY: dict[str, EnvSpec] = {}
# Families that can make names they did not register (any OCAtari game by name).
_FALLBACKS: list[Callable[[str], EnvSpec | None]] = []


GYM_NAMESPACE = "c2c"


def gym_id(name: str) -> str:
    """The Gymnasium id of a c2c environment name: ``c2c/<name>-v0``."""
    return f"{GYM_NAMESPACE}/{name}-v0"


def _gym_entry(name: str, **options: Any) -> gym.Env:
    return make(name, **options)


def _register_gym(name: str) -> None:
    if gym_id(name) not in gym.registry:
        gym.register(id=gym_id(name), entry_point=partial(_gym_entry, name),
                     disable_env_checker=True, order_enforce=False)


def register(spec: EnvSpec) -> None:
    if spec.name in _REGISTRY:
        raise ValueError(f"environment name {spec.name!r} is registered twice")
    _REGISTRY[spec.name] = spec
    _register_gym(spec.name)


def register_fallback(resolver: Callable[[str], EnvSpec | None]) -> None:
    _FALLBACKS.append(resolver)


FAMILIES = ("flappy", "atari", "mujoco")


def _load_families() -> None:
    # Imported on first use, not at module top: each family registers its names
    # cheaply, and heavy libraries load only when an env is made.
    for family in FAMILIES:
        importlib.import_module(f"c2c.envs.{family}")


def spec(name: str) -> EnvSpec:
    key = name.lower()
    if key in _REGISTRY:
        return _REGISTRY[key]
    for resolve in _FALLBACKS:
        found = resolve(key)
        if found is not None:
            return found
    close = difflib.get_close_matches(key, list(_REGISTRY), n=3)
    hint = f" Did you mean {', '.join(close)}?" if close else ""
    raise UnknownName(
        f"unknown environment {name!r}.{hint} `c2c envs` lists every name; "
        f"known: {', '.join(sorted(_REGISTRY))}."
    )


def specs() -> list[EnvSpec]:
    return [_REGISTRY[k] for k in sorted(_REGISTRY, key=lambda n: (_REGISTRY[n].family, n))]


def make(name: str, **options: Any) -> gym.Env:
    """Build environment ``name`` with family-specific ``options``.

    An unknown name raises :class:`~c2c.errors.UnknownName` (a ``KeyError``), an
    unknown option :class:`~c2c.errors.BadOption` (a ``TypeError``) that lists the
    valid ones, and a bad option value :class:`~c2c.errors.BadValue` (a ``ValueError``)
    or :class:`~c2c.errors.BadOption` (the env's own ``TypeError``).
    """
    s = spec(name)
    unknown = sorted(set(options) - set(s.options))
    if unknown:
        raise BadOption(
            f"{s.name} has no option(s) {', '.join(unknown)}; "
            f"its options are: {', '.join(sorted(s.options)) or '(none)'}"
        )
    try:
        env = s.factory(**options)
    except C2CError:
        raise
    except TypeError as e:
        raise BadOption(f"{s.name}: {e}; `c2c envs` lists each option with its default") from e
    except ValueError as e:
        raise BadValue(f"{s.name}: {e}; `c2c envs` lists each option with its default") from e
    _register_gym(s.name)                  # names found by a fallback resolver, too
    env.unwrapped.spec = dataclasses.replace(gym.spec(gym_id(s.name)), kwargs=dict(options))
    return env


_load_families()          # every name is a Gymnasium id once c2c.envs is imported
