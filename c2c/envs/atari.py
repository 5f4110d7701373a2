"""Atari games through OCAtari, in c2c's object-level state schema.

Six games are registered with the reference protocol (``pong``, ``spaceinvaders``,
``asterix``, ``breakout``, ``fishingderby``, ``freeway``); any other game OCAtari
can read is made by its lowercase name (``kangaroo``, ``seaquest``, ...) through a
fallback resolver, with every ALE action meaning as an action name and the episode
ending at game over.

Emulation follows ``<Game>NoFrameskip-v4``: no sticky actions, ALE's own cap of
108,000 frames, one decision = the action repeated for ``frameskip`` (3) frames
with the rewards summed. The repetition is done inside ALE (the env's
``frameskip`` argument), so OCAtari reads the RAM once per decision instead of
once per frame; positions come from the RAM of the decision's last frame either
way. Each reset reseeds ALE with ``seed`` (42), so every episode starts the same.

State (see :mod:`c2c.schema`): for every OCAtari category of the game, lowercased,
``<cat>`` lists the box centres (OCAtari's top-left corner + half the size, floats),
``<cat>_size`` the [w, h] (ints) and ``<cat>_velocity`` the change of each centre
since the previous decision (floats; 0 for an instance that is new), tracking
OCAtari's object instances by identity. OCAtari's own ``dx, dy`` are per frame (and
always 0 for Asterix) and are not used. ``<cat>_orientation`` appears when every
instance of the category has an orientation. ``score`` is the sum of the ALE rewards
of the episode (for Pong that is own points minus the opponent's).

The option ``conventions="reference"`` gives the observations and episode rules of
the reference implementation that produced the paper's numbers, so that programs
written for it (the paper's published controllers) play here as they played there
(reference-facts section 2a): one decision is 3 separate one-frame OCAtari steps;
positions are OCAtari's top-left ``x, y`` (as floats), sizes its ``w, h``;
velocities are OCAtari's last-frame ``dx, dy``, zeroed in the reset state except
in Pong; Pong keeps one object per category (the last one wins) and adds
``enemy_score``; Freeway sorts its objects by (y, x) and gives per-decision
velocities rounded to 0.1; invisible objects are kept; episodes end when lost or
won (checked every frame) or at the cap, and game over alone does not end one.
Programs then find the reference's object API (:class:`c2c.schema.ReferenceObjects`)
and are called once on the reset state before the episode, as the reference did.
``conventions="c2c"`` (the default) is the schema documented above.

ocatari and ale_py are imported only when an environment is made.
"""
from __future__ import annotations

import importlib
import importlib.util
import numbers
import os
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import gymnasium as gym

from c2c.envs import GENERIC_MISSION, EnvSpec, GameFacts, end_words, register, register_fallback
from c2c.envs.spaces import ActionNames, StateDict
from c2c.schema import CONVENTIONS

FRAMESKIP = 3                      # frames per decision (the action is repeated)
STICKY_ACTIONS = 0.0               # ALE repeat_action_probability of the v4 ids
RESET_SEED = 42                    # the reference resets every episode with this seed
ALE_FRAME_LIMIT = 108_000          # max_num_frames_per_episode of the v4 ids (ALE truncates)
PONG_WIN_POINTS = 21               # a Pong game ends when either side reaches this
PONG_STALL_LIMIT = 3_000           # decisions without a point before a Pong episode is stopped
PONG_CAP = 50_000
LIFE_GAME_CAP = 6_000              # Space Invaders, Asterix, Breakout
FISHING_DERBY_CAP = 6_000
FREEWAY_CAP = 3_000
FALLBACK_CAP = 6_000               # any other OCAtari game
PONG_ACTION_INDICES = {"noop": 0, "up": 2, "down": 3}   # ALE indices given by the reference

# How an episode ends and what counts as won / lost:
#   "points"      Pong: a side reaches PONG_WIN_POINTS (won if it is us), stall stop;
#   "first_life"  ends when a life is lost (lost), or at game over (lost);
#   "margin"      ends at game over; won / lost by the sign of the score;
#   "timer"       ends at game over (the game's clock) or the cap; never won or lost;
#   "game_over"   ends at game over; lost if the game has lives, else neither.
END_RULES = ("points", "first_life", "margin", "timer", "game_over")

# The end reasons of info["end"] (besides "cap", and "points", which is told as won / lost),
# in the words the feedback uses.
END_WORDS = end_words({
    "stall": "stopped because no point was scored for too many ticks (stall limit)",
    "life_lost": "ended when the first life was lost",
    "game_over": "ended at game over",
    "frame_limit": "stopped at the emulator's frame limit",
    "timer": "ended when the game's clock ran out",
})


def _facts(mission: str = GENERIC_MISSION, ignore_contacts: tuple[str, ...] = (),
           player: str = "player") -> GameFacts:
    return GameFacts(mission=mission, player=player, ignore_contacts=ignore_contacts, end_words=END_WORDS)


# What the prompts say about each game (mission line, the entity whose contacts are noted).
FACTS = {
    "pong": _facts("You control the player's paddle. Get the highest score you can."),
    "spaceinvaders": _facts("You control the player's cannon. Get the highest score you can.",
                            ignore_contacts=("shield",)),
    "asterix": _facts("You control the player. Get the highest score you can."),
    "breakout": _facts("You control the player's paddle. Get the highest score you can."),
    "fishingderby": _facts("You control the player's fishing line. Get the highest score you can."),
    "freeway": _facts("You control the chicken. Get the highest score you can.", player="chicken"),
}

_COMMON_OPTIONS = {
    "frameskip": f"frames per decision, the action repeated (default {FRAMESKIP})",
    "sticky_actions": f"ALE repeat_action_probability (default {STICKY_ACTIONS})",
    "seed": f"ALE seed used by every reset() without a seed; None: no reseed (default {RESET_SEED})",
    "render_mode": "None or 'rgb_array' (the ALE screen, 210x160x3) (default None)",
    "conventions": "'c2c' (default): box centres, velocities per decision; 'reference': the reference "
                   "implementation's observations, episode rules and object API (top-left corners, "
                   "last-frame velocities, per-game rules)",
}


@dataclass(frozen=True)
class AtariRules:
    """The protocol of one game: which ROM, which actions, how an episode ends."""

    name: str                                 # c2c name, lowercase
    ocatari_game: str                         # OCAtari / ALE name, e.g. "SpaceInvaders"
    env_id: str                               # Gymnasium id
    actions: tuple[tuple[str, str], ...]      # (c2c action name, ALE action meaning)
    end_rule: str
    cap: int
    summary: str


def _same_names(*meanings: str) -> tuple[tuple[str, str], ...]:
    return tuple((m.lower(), m) for m in meanings)


def _v4(game: str) -> str:
    return f"{game}NoFrameskip-v4"


_ALL_MEANINGS = (
    "NOOP", "FIRE", "UP", "RIGHT", "LEFT", "DOWN", "UPRIGHT", "UPLEFT", "DOWNRIGHT",
    "DOWNLEFT", "UPFIRE", "RIGHTFIRE", "LEFTFIRE", "DOWNFIRE", "UPRIGHTFIRE",
    "UPLEFTFIRE", "DOWNRIGHTFIRE", "DOWNLEFTFIRE",
)

GAMES: dict[str, AtariRules] = {r.name: r for r in (
    AtariRules("pong", "Pong", _v4("Pong"),
               (("noop", "NOOP"), ("up", "RIGHT"), ("down", "LEFT")), "points", PONG_CAP,
               "Pong: move your paddle (right side) to return the ball; first to 21 wins."),
    AtariRules("spaceinvaders", "SpaceInvaders", _v4("SpaceInvaders"),
               _same_names("NOOP", "FIRE", "RIGHT", "LEFT", "RIGHTFIRE", "LEFTFIRE"),
               "first_life", LIFE_GAME_CAP,
               "Space Invaders: shoot the aliens; the episode ends at the first life lost."),
    AtariRules("asterix", "Asterix", _v4("Asterix"),
               _same_names("NOOP", "UP", "RIGHT", "LEFT", "DOWN", "UPRIGHT", "UPLEFT",
                           "DOWNRIGHT", "DOWNLEFT"),
               "first_life", LIFE_GAME_CAP,
               "Asterix: collect rewards and dodge the lyres; ends at the first life lost."),
    AtariRules("breakout", "Breakout", _v4("Breakout"),
               _same_names("NOOP", "FIRE", "RIGHT", "LEFT"), "first_life", LIFE_GAME_CAP,
               "Breakout: fire to serve, keep the ball up; ends at the first ball lost."),
    AtariRules("fishingderby", "FishingDerby", _v4("FishingDerby"),
               _same_names(*_ALL_MEANINGS), "margin", FISHING_DERBY_CAP,
               "Fishing Derby: hook fish before the other angler; score = own minus opponent."),
    AtariRules("freeway", "Freeway", _v4("Freeway"),
               _same_names("NOOP", "UP", "DOWN"), "timer", FREEWAY_CAP,
               "Freeway: take the chicken up across ten lanes of traffic as often as possible."),
)}


class AtariGame(gym.Env):
    """One OCAtari game (RAM mode) with named actions and state-dict observations.

    ``step`` returns ``(state, reward, terminated, truncated, info)`` in Gymnasium's
    order; ``reward`` is the ALE reward summed over the decision's frames. ``info``
    holds ``tick`` (decisions so far), ``score``, ``lives``, ``reward`` and ``end``
    (None while running, else one of "points", "life_lost", "game_over", "stall",
    "cap", "frame_limit").
    """

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, rules: AtariRules, *, frameskip: int = FRAMESKIP,
                 sticky_actions: float = STICKY_ACTIONS, max_decisions: int | None = None,
                 seed: int | None = RESET_SEED, render_mode: str | None = None,
                 stall_limit: int = PONG_STALL_LIMIT, conventions: str = "c2c"):
        if conventions not in CONVENTIONS:
            raise ValueError(f"conventions must be one of {', '.join(map(repr, CONVENTIONS))}, not {conventions!r}")
        if rules.end_rule not in END_RULES:
            raise ValueError(f"unknown end rule {rules.end_rule!r}; known: {', '.join(END_RULES)}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', not {render_mode!r}")
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")   # ocatari imports pygame
        from ocatari.core import OCAtari

        self.rules = rules
        self.conventions = conventions
        self.frameskip = int(frameskip)
        self.sticky_actions = float(sticky_actions)
        self.max_decisions = rules.cap if max_decisions is None else int(max_decisions)
        self.stall_limit = int(stall_limit) if rules.end_rule == "points" else None
        self.reset_seed = seed
        self.render_mode = render_mode
        ale_kwargs = {} if rules.env_id.endswith("NoFrameskip-v4") else {
            "full_action_space": False, "max_num_frames_per_episode": ALE_FRAME_LIMIT}
        # obs_mode "ori" with no buffer stacks: OCAtari keeps no frame or object stacks;
        # ALE's own observation is the 128-byte RAM, the cheapest one (c2c ignores it).
        # The reference steps OCAtari one frame at a time (objects re-read after every frame).
        self.ocatari = OCAtari(rules.env_id, mode="ram", hud=False, obs_mode="ori",
                               create_buffer_stacks=[], obs_type="ram",
                               frameskip=1 if conventions == "reference" else self.frameskip,
                               repeat_action_probability=self.sticky_actions, **ale_kwargs)
        meanings = self.ocatari.get_action_meanings()
        missing = [m for _, m in rules.actions if m not in meanings]
        if missing:
            raise ValueError(f"{rules.env_id} has no ALE action(s) {missing}; it has {meanings}")
        self._ale_action = {name: meanings.index(m) for name, m in rules.actions}
        if rules.name == "pong":
            assert self._ale_action == PONG_ACTION_INDICES, self._ale_action
        self.action_space = ActionNames([name for name, _ in rules.actions])
        self.observation_space = StateDict()

        ram_module = importlib.import_module(f"ocatari.ram.{rules.ocatari_game.lower()}")
        # Category class -> its state keys, in OCAtari's order; classes met later are added.
        self._keys = {getattr(ram_module, c): _category_keys(c)
                      for c in getattr(ram_module, "MAX_NB_OBJECTS", {})}
        self._previous: list[tuple[Any, float, float] | None] = []
        self._previous_sorted: dict[str, list] = {}
        self._tick = 0
        self._done = True

    @property
    def cap(self) -> int:
        """The episode cap in decisions (the ``max_decisions`` option)."""
        return self.max_decisions

    @property
    def object_api(self):
        """The ``objects`` function programs find in their namespace for this env's conventions."""
        from c2c.schema import objects_for
        return objects_for(self.conventions)

    @property
    def probe_before_episode(self) -> bool:
        """True if the runner calls the policy once on the reset state before the episode (the reference did)."""
        return self.conventions == "reference"

    # -- Gymnasium API -----------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; without ``seed`` ALE is reseeded with the ``seed`` option."""
        super().reset(seed=seed)
        ale_seed = self.reset_seed if seed is None else seed
        _, info = self.ocatari.reset(seed=ale_seed)
        self._tick = 0
        self._score = 0
        self._points = [0, 0]                  # Pong: own, opponent
        self._since_point = 0
        self._lives = int(info["lives"])
        self._lives_at_reset = self._lives
        self._won = self._lost = False
        self._done = False
        self._previous = []
        if self.conventions == "reference":
            self._frames = 0
            self._frame_lives = None           # lives at the previous frame (baseline: the first frame)
            self._last_change = 0              # Pong: the last decision that changed the score
            return self._observe_reference(reset=True), self._info(0, None)
        return self._observe(), self._info(0, None)

    def step(self, action: str):
        if self._done:
            raise RuntimeError("the episode has ended (or never started); call reset()")
        index = self.ale_action(action)
        if self.conventions == "reference":
            return self._step_reference(index)
        # OCAtari returns (obs, reward, truncated, terminated, info): the last two swapped.
        _, reward, frame_limit, game_over, info = self.ocatari.step(index)
        reward = int(reward)
        self._tick += 1
        self._score += reward
        lives = int(info["lives"])
        end = self._end(reward, lives, game_over)
        self._lives = lives
        if end is None and frame_limit:
            end = "frame_limit"
        if end is None and self._tick >= self.max_decisions:
            end = "cap"
        self._done = end is not None
        terminated = end in ("points", "life_lost", "game_over")
        return self._observe(), float(reward), terminated, self._done and not terminated, \
            self._info(reward, end)

    def ale_action(self, name: str) -> int:
        """The ALE action index that action ``name`` sends."""
        return self._ale_action[self.action_space.check(name)]

    def render(self):
        """The current ALE screen, (210, 160, 3) uint8, in ``rgb_array`` mode; else None."""
        if self.render_mode == "rgb_array":
            return self.ocatari.getScreenRGB()
        return None

    def close(self):
        self.ocatari.close()

    def protocol(self) -> dict:
        """The protocol constants of this environment, JSON-able, for run records."""
        return {
            "family": "atari",
            "game": self.rules.name,
            "env_id": self.rules.env_id,
            "ocatari_mode": "ram",
            "frameskip": self.frameskip,
            "frame_repetition": "ale",
            "sticky_actions": self.sticky_actions,
            "reset_seed": self.reset_seed,
            "max_decisions": self.max_decisions,
            "stall_limit": self.stall_limit,
            "end_rule": self.rules.end_rule,
            "ale_frame_limit": ALE_FRAME_LIMIT,
            "actions": {name: meaning for name, meaning in self.rules.actions},
            "conventions": self.conventions,
        }

    # -- episode rules -----------------------------------------------------------------

    def _end(self, reward: int, lives: int, game_over: bool) -> str | None:
        """Apply the game's end rule to one decision; set won / lost; return why it ended."""
        rule = self.rules.end_rule
        if rule == "points":
            if reward:
                self._points[0 if reward > 0 else 1] += 1
                self._since_point = 0
            else:
                self._since_point += 1
            own, opponent = self._points
            if own >= PONG_WIN_POINTS or opponent >= PONG_WIN_POINTS or game_over:
                self._won, self._lost = own > opponent, opponent > own
                return "points"
            return "stall" if self._since_point >= self.stall_limit else None
        if rule == "first_life":
            if lives < self._lives or game_over:
                self._lost = True
                return "life_lost" if lives < self._lives else "game_over"
            return None
        if not game_over:
            return None
        if rule == "margin":
            self._won, self._lost = self._score > 0, self._score < 0
        elif rule == "game_over":
            self._lost = self._lives_at_reset > 0
        return "game_over"

    def _step_reference(self, index: int):
        """One decision under the reference's rules: up to ``frameskip`` one-frame steps.

        Rewards are summed; won and lost are checked after every frame, and the frame
        loop stops early at game over, at the frame limit, or once the episode is won
        or lost. The episode ends only when it is won or lost, at the stall limit
        (Pong) or at the cap: game over alone does not end it (Fishing Derby and
        Freeway play on to their caps, as in the reference).
        """
        rule = self.rules.end_rule
        reward = 0
        frame_limit = False
        for _ in range(self.frameskip):
            _, r, frame_limit, game_over, info = self.ocatari.step(index)   # truncated, terminated swapped
            r = int(r)
            reward += r
            self._frames += 1
            lives = int(info["lives"])
            if rule == "points":
                if r:
                    self._points[0 if r > 0 else 1] += abs(r)
                own, opponent = self._points
                self._won, self._lost = own >= PONG_WIN_POINTS, opponent >= PONG_WIN_POINTS
            elif rule == "first_life":
                if self._frame_lives is not None and lives < self._frame_lives:
                    self._lost = True
                self._frame_lives = lives
            elif rule == "timer" and self._frames >= FREEWAY_CAP * FRAMESKIP:
                self._lost = True
            self._lives = lives
            if game_over or frame_limit or self._won or self._lost:
                break
        self._score += reward
        if reward and rule == "points":
            self._last_change = self._tick
        self._tick += 1
        end = None
        if self._won or self._lost:
            end = {"points": "points", "first_life": "life_lost", "timer": "timer"}.get(rule, "game_over")
        elif frame_limit:
            end = "frame_limit"
        elif self.stall_limit is not None and self._tick - self._last_change >= self.stall_limit:
            end = "stall"
        elif self._tick >= self.max_decisions:
            end = "cap"
        self._done = end is not None
        terminated = self._won or self._lost
        return self._observe_reference(), float(reward), terminated, self._done and not terminated, \
            self._info(reward, end)

    def _observe_reference(self, reset: bool = False) -> dict:
        """The state as the reference built it from OCAtari's objects (see the module docstring).

        Keys are the lowercased OCAtari class names in the order their first object
        appears, each followed by its ``_size`` and ``_velocity`` keys, then ``score``
        (Pong: own points; else the summed reward), ``enemy_score`` (Pong), ``won``
        and ``lost``.
        """
        from ocatari.ram.game_objects import NoObject
        objects = [o for o in self.ocatari.objects if not isinstance(o, NoObject)]
        game = self.rules.name
        groups: dict[str, list] = {}
        for o in objects:
            key = o.__class__.__name__.lower()
            if game == "pong":
                groups[key] = [o]               # one per category: the last instance wins
            else:
                groups.setdefault(key, []).append(o)
        state: dict[str, Any] = {}
        previous = self._previous_sorted if game == "freeway" and not reset else {}
        self._previous_sorted = {}
        for key, members in groups.items():
            if game == "freeway":
                members.sort(key=lambda o: (o.y, o.x))
            positions = [[float(o.x), float(o.y)] for o in members]
            if game == "freeway":
                before = previous.get(key, [])
                velocities = [[round(p[0] - before[i][0], 1), round(p[1] - before[i][1], 1)]
                              if i < len(before) else [0.0, 0.0] for i, p in enumerate(positions)]
                self._previous_sorted[key] = positions
            elif reset and game != "pong":
                velocities = [[0, 0] for _ in members]
            else:
                velocities = [[_plain(o.dx), _plain(o.dy)] for o in members]
            state[key] = positions
            state[key + "_size"] = [[_plain(o.w), _plain(o.h)] for o in members]
            state[key + "_velocity"] = velocities
        if game == "pong":
            state["score"] = [self._points[0]]
            state["enemy_score"] = [self._points[1]]
        else:
            state["score"] = [self._score]
        state["won"] = self._won
        state["lost"] = self._lost
        return state

    def _info(self, reward: int, end: str | None) -> dict:
        return {"tick": self._tick, "score": self._score, "lives": self._lives,
                "reward": reward, "end": end}

    # -- state -------------------------------------------------------------------------

    def _observe(self) -> dict:
        """Build the state dict from OCAtari's current objects (NoObject slots dropped).

        An object's previous centre is that of the same instance (found by identity), or
        else, because OCAtari re-creates some objects every frame (Asterix's enemies and
        consumables), that of the object that held the same list slot if it was of the
        same class and is gone now.
        """
        state: dict[str, Any] = {}
        groups = {cls: self._group(state, keys) for cls, keys in self._keys.items()}
        objects = self.ocatari.objects
        previous = self._previous             # slot -> (object, cx, cy) at the last decision
        n_previous = len(previous)
        current: list[tuple[Any, float, float] | None] = [None] * len(objects)
        by_id = present = None                # built only when an object left its slot
        for slot, obj in enumerate(objects):
            if not obj:                       # NoObject placeholder or an invisible object
                continue
            cls = obj.__class__
            group = groups.get(cls)
            if group is None:                 # a category the game module did not declare
                keys = self._keys[cls] = _category_keys(cls.__name__)
                group = groups[cls] = self._group(state, keys)
            x, y = obj.xy
            w, h = obj.wh
            cx, cy = float(x + w * 0.5), float(y + h * 0.5)
            before = previous[slot] if slot < n_previous else None
            if before is None or before[0] is not obj:
                if by_id is None:             # the entries hold their objects: ids are unique
                    by_id = {id(e[0]): e for e in previous if e is not None}
                    present = {id(o) for o in objects}
                moved = by_id.get(id(obj))
                if moved is not None:
                    before = moved
                elif before is not None and (before[0].__class__ is not cls
                                             or id(before[0]) in present):
                    before = None
            group[0].append([cx, cy])
            group[1].append([int(w), int(h)])
            group[2].append([cx - before[1], cy - before[2]] if before else [0.0, 0.0])
            group[3].append(obj)
            current[slot] = (obj, cx, cy)
        self._previous = current
        for cls, (_, _, _, members) in groups.items():
            if members and members[0].orientation is not None:
                orientations = [o.orientation for o in members]
                if None not in orientations:
                    state[self._keys[cls][3]] = [int(getattr(o, "value", o)) for o in orientations]
        state["score"] = [self._score]
        state["won"] = self._won
        state["lost"] = self._lost
        return state

    @staticmethod
    def _group(state: dict, keys: tuple[str, str, str, str]) -> tuple[list, list, list, list]:
        """New centre, size and velocity lists for a category in ``state``; a member list."""
        group = ([], [], [], [])
        state[keys[0]], state[keys[1]], state[keys[2]] = group[:3]
        return group


def _plain(value: Any) -> int | float:
    """A Python int or float of an OCAtari number (some are numpy scalars): JSON-able, same value."""
    return int(value) if isinstance(value, numbers.Integral) else float(value)


def _category_keys(class_name: str) -> tuple[str, str, str, str]:
    """The state keys of an OCAtari category: centres, sizes, velocities, orientations."""
    key = class_name.lower()
    return key, key + "_size", key + "_velocity", key + "_orientation"


# -- registration -----------------------------------------------------------------------

def _options(rules: AtariRules) -> dict[str, str]:
    options = {"max_decisions": f"decision cap (default {rules.cap})", **_COMMON_OPTIONS}
    if rules.end_rule == "points":
        options["stall_limit"] = f"decisions without a point before stopping (default {PONG_STALL_LIMIT})"
    return options


def _spec(rules: AtariRules) -> EnvSpec:
    def factory(**options: Any) -> AtariGame:
        return AtariGame(rules, **options)

    return EnvSpec(name=rules.name, family="atari", summary=rules.summary,
                   actions=tuple(name for name, _ in rules.actions),
                   options=_options(rules), factory=factory, facts=FACTS.get(rules.name, _facts()))


def _ocatari_modules() -> set[str]:
    """Names of OCAtari's RAM modules, found without importing ocatari."""
    found = importlib.util.find_spec("ocatari")
    if found is None or not found.submodule_search_locations:
        return set()
    ram_dir = os.path.join(found.submodule_search_locations[0], "ram")
    return {f[:-3] for f in os.listdir(ram_dir) if f.endswith(".py")}


@lru_cache(maxsize=None)
def resolve(name: str) -> EnvSpec | None:
    """An EnvSpec for any other OCAtari game by lowercase name (``"kangaroo"``), else None.

    Actions are all the game's ALE action meanings, lowercased; the episode ends at game
    over (lost if the game has lives) or after FALLBACK_CAP decisions.
    """
    if name in GAMES or name not in _ocatari_modules():
        return None
    from ale_py import roms
    from ale_py.env import AtariEnv

    rom = next((r for r in roms.get_all_rom_ids() if r.replace("_", "") == name), None)
    if rom is None:
        return None
    game = rom.title().replace("_", "")          # ALE's snake_case id -> PascalCase name
    legacy = _v4(game) in gym.registry
    ale = AtariEnv(game=rom)
    meanings = ale.get_action_meanings()
    ale.close()
    rules = AtariRules(name, game, _v4(game) if legacy else f"ALE/{game}-v5",
                       _same_names(*meanings), "game_over", FALLBACK_CAP,
                       f"{game} (OCAtari, any game by name): ends at game over.")
    return _spec(rules)


for _rules in GAMES.values():
    register(_spec(_rules))
register_fallback(resolve)
