"""Prompt templates (text files beside this module) and the per-game facts prompts use.

Everything a prompt says about a particular game lives here, in one place:
the mission line, which entity is the player (for CONTACT notes), and the
fallback action the runner plays when a policy fails.
"""
from __future__ import annotations

from dataclasses import dataclass
from importlib import resources


@dataclass(frozen=True)
class GameFacts:
    mission: str
    player: str | None          # the entity whose contacts are noted in the transition table
    fallback: str = "noop"
    ignore_contacts: tuple[str, ...] = ()


GENERIC_MISSION = "Play the game as the player and get the highest score you can."

GAMES: dict[str, GameFacts] = {
    "pong": GameFacts("You control the player's paddle. Get the highest score you can.", "player"),
    "spaceinvaders": GameFacts("You control the player's cannon. Get the highest score you can.", "player",
                               ignore_contacts=("shield",)),
    "asterix": GameFacts("You control the player. Get the highest score you can.", "player"),
    "breakout": GameFacts("You control the player's paddle. Get the highest score you can.", "player"),
    "fishingderby": GameFacts("You control the player's fishing line. Get the highest score you can.", "player"),
    "freeway": GameFacts("You control the chicken. Get the highest score you can.", "chicken"),
    "flappy": GameFacts("You control the bird. Stay alive as long as you can and get the highest score you can.",
                        "bird", ignore_contacts=()),
}


# The continuous (feature-map) prompts, by the name a run records in its protocol -> template file.
# "paper": the information of the paper's prompt and no more (reference-facts 3c), the default;
# "informative": c2c's first, richer prompt (mission, actuators and bounds, time step and cap, how
# the terms are standardised, weighted and clipped). Runs recorded before the choice existed carry
# no "prompt" field and used "informative"; that template must stay byte for byte as it is, or
# their cassettes stop replaying.
CONTINUOUS_PROMPTS = {"paper": "continuous_paper", "informative": "continuous"}
LEGACY_CONTINUOUS_PROMPT = "informative"


def facts(game: str) -> GameFacts:
    return GAMES.get(game, GameFacts(GENERIC_MISSION, "player"))


def template(name: str) -> str:
    return resources.files(__package__).joinpath(f"{name}.txt").read_text(encoding="utf-8")
