"""Prompt templates (text files beside this module), and the per-game facts prompts use.

What a prompt says about a particular game (the mission line, which entity is
the player for CONTACT notes, the fallback action the runner plays when a policy
fails, the words for how an episode ended) belongs to the game's env spec
(:class:`c2c.envs.GameFacts`); :func:`facts` reads it from there.
"""
from __future__ import annotations

from importlib import resources

from c2c.envs import GameFacts, spec
from c2c.errors import BadValue, UnknownName


# The continuous (feature-map) prompts, by the name a run records in its protocol -> template file.
# "paper": the information of the paper's prompt and no more (reference-facts 3c), the default;
# "informative": c2c's first, richer prompt (mission, actuators and bounds, time step and cap, how
# the terms are standardised, weighted and clipped). Runs recorded before the choice existed carry
# no "prompt" field and used "informative"; that template must stay byte for byte as it is, or
# their cassettes stop replaying.
CONTINUOUS_PROMPTS = {"paper": "continuous_paper", "informative": "continuous"}
LEGACY_CONTINUOUS_PROMPT = "informative"


def facts(game: str) -> GameFacts:
    """The facts of discrete game ``game``, from its env spec (see :class:`c2c.envs.GameFacts`).

    A game c2c has not registered (a user's own env, made by their own factory) gets
    the generic facts: the generic mission, entity "player", fallback "noop".
    """
    try:
        found = spec(game)
    except UnknownName:
        return GameFacts()
    if found.facts is None:
        raise BadValue(f"{found.name} is a {found.family} task, not a discrete game: it has no mission or "
                       "fallback action; `c2c envs` lists the games")
    return found.facts


def template(name: str) -> str:
    return resources.files(__package__).joinpath(f"{name}.txt").read_text(encoding="utf-8")
