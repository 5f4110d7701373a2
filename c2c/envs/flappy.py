"""Flappy Bird: the paper's own game, reproduced to the number, as a ``gymnasium.Env``.

Pure Python and fast (the hot path builds no numpy objects). One tick, in order:

1. scheduled dynamics changes whose ``at_tick`` equals the tick counter fire
   (the counter still holds the number of ticks already taken, so ``at_tick=500``
   acts from the 501st tick on);
2. ``flap`` sets ``vy = flap``; ``noop`` leaves ``vy`` alone;
3. ``vy += gravity - drag * vy``, clamped to ``[-VY_LIMIT, VY_LIMIT]``; ``y += vy``;
4. pipes move left by ``pipe_speed``; a pipe whose left edge is left of ``-PIPE_W``
   is dropped; a new pipe spawns at ``SPAWN_X`` when there is none or the last one
   is ``PIPE_SPACING`` in from the right edge of the screen;
5. a pipe scores (+1) once, when its right edge passes the bird's centre x;
6. collisions end the episode: ceiling, ground, or a pipe box outside its gap.

Gap centres come from mulberry32 (the 32-bit JavaScript PRNG), one draw per
spawned pipe, re-seeded at every reset, so every episode sees the same pipes.

Dynamics changes (the transfer study's eight, in :data:`VARIANTS`), physics
overrides and mid-episode schedules are options of one class, not subclasses.
"""
from __future__ import annotations

from typing import Any, Iterable

import gymnasium as gym
import numpy as np

from c2c.envs import EnvSpec, GameFacts, end_words, register
from c2c.envs.spaces import ActionNames, StateDict

# --- Geometry (pixels; y grows downward) --------------------------------------
SCREEN_W = 420
SCREEN_H = 600
GROUND_H = 64
FLOOR_Y = SCREEN_H - GROUND_H          # 536: the ground's top edge
BIRD_X = 110                           # the bird's fixed centre x
BIRD_SIZE = 26                         # collision box, square
BIRD_HALF = BIRD_SIZE / 2              # 13
START_Y = 0.42 * SCREEN_H              # 252
PIPE_W = 58
PIPE_SPACING = 210                     # spawn when SCREEN_W - last.x >= this
SPAWN_X = SCREEN_W + PIPE_W            # 478
GAP_MARGIN = 70                        # the gap keeps this far from ceiling and floor
VY_LIMIT = 15                          # |vy| clamp
BOUNDARY_H = 20                        # thickness of the ground / ceiling boxes in the state
OBS_DECIMALS = 1                       # observation values are rounded to 0.1

# State-dict boxes that never change, as plain floats (centre x, centre y, w, h).
_BIRD_CX, _BIRD_W = float(BIRD_X), float(BIRD_SIZE)
_PIPE_W, _PIPE_HALF_W = float(PIPE_W), PIPE_W / 2
_WALL_CX, _WALL_W, _WALL_H = SCREEN_W / 2, float(SCREEN_W), float(BOUNDARY_H)
_GROUND_CY = FLOOR_Y + BOUNDARY_H / 2          # 546
_CEILING_CY = -BOUNDARY_H / 2                  # -10

# render() colours (RGB)
SKY_RGB, PIPE_RGB, GROUND_RGB, BIRD_RGB = (112, 197, 206), (84, 170, 60), (222, 216, 149), (245, 200, 40)

# --- Physics, the base game ----------------------------------------------------
PHYSICS: dict[str, float] = {
    "gravity": 1.15,
    "drag": 0.0,
    "flap": -11.5,
    "pipe_speed": 4.2,
    "gap": 168.0,
}
PHYSICS_DOC = {
    "gravity": "added to vy every tick",
    "drag": "vy -= drag * vy every tick",
    "flap": "vy is set to this on a flap",
    "pipe_speed": "pixels pipes move left per tick",
    "gap": "pipe gap height for newly spawned pipes",
}

# --- Evaluation protocol ---------------------------------------------------------
MAX_TICKS = 20_000
PIPE_SEED = 42
ACTIONS = ("flap", "noop")

# The eight dynamics changes of the transfer study: overrides and/or a schedule.
VARIANTS: dict[str, dict[str, Any]] = {
    "heavy": {"physics": {"gravity": 1.725}},
    "drag": {"physics": {"drag": 0.2}},
    "shift": {"schedule": [(500, {"gravity": 1.725})]},
    "narrow": {"physics": {"gap": 120.0}},
    "floaty": {"physics": {"flap": -7.0}},
    "moon": {"physics": {"gravity": 0.575, "flap": -6.9}},
    "fast": {"physics": {"pipe_speed": 6.3}},
    "inverted": {"physics": {"gravity": -1.15, "flap": 11.5}},
}

_M32 = 0xFFFFFFFF
# physics parameter -> the attribute holding its value during an episode
_PHYSICS_ATTR = {"gravity": "_gravity", "drag": "_drag", "flap": "_flap",
                 "pipe_speed": "_speed", "gap": "_gap"}


class Mulberry32:
    """The mulberry32 generator on an unsigned 32-bit state; ``random()`` is in [0, 1)."""

    __slots__ = ("state",)

    def __init__(self, seed: int):
        self.state = seed & _M32

    def random(self) -> float:
        self.state = a = (self.state + 0x6D2B79F5) & _M32
        t = ((a ^ (a >> 15)) * (a | 1)) & _M32
        t = ((t + (((t ^ (t >> 7)) * (t | 61)) & _M32)) & _M32) ^ t
        return (t ^ (t >> 14)) / 4294967296


class _Pipe:
    """One pipe: left edge ``x``, its gap, whether it scored, and its fixed state boxes."""

    __slots__ = ("x", "gap_top", "gap_bottom", "scored", "top_y", "top_h", "bottom_y", "bottom_h")

    def __init__(self, gap_top: float, gap_bottom: float):
        self.x = float(SPAWN_X)
        self.gap_top = gap_top
        self.gap_bottom = gap_bottom
        self.scored = False
        self.top_y = round(gap_top / 2, OBS_DECIMALS)
        self.top_h = round(gap_top, OBS_DECIMALS)
        self.bottom_y = round((gap_bottom + FLOOR_Y) / 2, OBS_DECIMALS)
        self.bottom_h = round(FLOOR_Y - gap_bottom, OBS_DECIMALS)


def _check_physics(values: dict[str, Any], where: str) -> dict[str, float]:
    unknown = sorted(set(values) - set(PHYSICS))
    if unknown:
        raise ValueError(
            f"unknown physics parameter(s) {', '.join(unknown)} in {where}; "
            f"valid ones are: {', '.join(PHYSICS)}"
        )
    return {k: float(v) for k, v in values.items()}


def _check_schedule(schedule: Iterable[Any]) -> list[tuple[int, dict[str, float]]]:
    events = []
    for entry in schedule:
        at_tick, changes = entry
        if isinstance(at_tick, bool) or int(at_tick) != at_tick or at_tick < 0:
            raise ValueError(f"schedule at_tick must be a non-negative int, got {at_tick!r}")
        events.append((int(at_tick), _check_physics(dict(changes), "schedule")))
    return sorted(events, key=lambda e: e[0])   # stable: same-tick events keep their order


class FlappyBird(gym.Env):
    """The paper's Flappy Bird. Actions are names (``"flap"``, ``"noop"``); states are dicts.

    Options: ``variant`` (one of :data:`VARIANTS` or None), physics overrides
    (``gravity``, ``drag``, ``flap``, ``pipe_speed``, ``gap``; applied on top of the
    variant), ``schedule`` (``[(at_tick, {param: value}), ...]`` mid-episode changes,
    after the variant's own), ``max_ticks`` (episode cap, truncation; None for no cap),
    ``pipe_seed`` (mulberry32 seed used by ``reset(seed=None)``), ``render_mode``
    (None or ``"rgb_array"``), ``conventions`` (``"c2c"`` or ``"reference"``: the same
    game either way, because c2c's Flappy Bird already gives what the reference gave,
    box centres and per-tick velocities, with the same object API; the option exists so
    that one ``--conventions reference`` works across games, and run records state it).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        *,
        variant: str | None = None,
        gravity: float | None = None,
        drag: float | None = None,
        flap: float | None = None,
        pipe_speed: float | None = None,
        gap: float | None = None,
        schedule: Iterable[Any] | None = None,
        max_ticks: int | None = MAX_TICKS,
        pipe_seed: int = PIPE_SEED,
        render_mode: str | None = None,
        conventions: str = "c2c",
    ):
        from c2c.schema import CONVENTIONS
        if conventions not in CONVENTIONS:
            raise ValueError(f"conventions must be one of {', '.join(map(repr, CONVENTIONS))}, not {conventions!r}")
        if variant is not None and variant not in VARIANTS:
            raise ValueError(f"unknown flappy variant {variant!r}; valid ones are: {', '.join(VARIANTS)}")
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if max_ticks is not None and max_ticks < 1:
            raise ValueError(f"max_ticks must be positive or None, got {max_ticks!r}")
        recipe = VARIANTS.get(variant, {})
        overrides = {"gravity": gravity, "drag": drag, "flap": flap, "pipe_speed": pipe_speed, "gap": gap}
        self.variant = variant
        self.conventions = conventions
        self.physics = {**PHYSICS, **recipe.get("physics", {}),
                        **_check_physics({k: v for k, v in overrides.items() if v is not None}, "options")}
        self.schedule = _check_schedule([*recipe.get("schedule", ()), *(schedule or ())])
        self.max_ticks = max_ticks
        self.pipe_seed = int(pipe_seed)
        self.render_mode = render_mode
        self.action_space = ActionNames(ACTIONS)
        self.observation_space = StateDict()
        self._done = True
        self._pipes: list[_Pipe] = []

    @property
    def cap(self) -> int | None:
        """The episode cap in ticks (the ``max_ticks`` option; None: no cap)."""
        return self.max_ticks

    # --- protocol ----------------------------------------------------------------
    def protocol(self) -> dict[str, Any]:
        """Every constant of the game as configured: physics, geometry, cap, seed, schedule."""
        return {
            "game": "flappy",
            "variant": self.variant,
            **self.physics,
            "schedule": [[at, dict(changes)] for at, changes in self.schedule],
            "vy_limit": VY_LIMIT,
            "screen_w": SCREEN_W,
            "screen_h": SCREEN_H,
            "floor_y": FLOOR_Y,
            "bird_x": BIRD_X,
            "bird_size": BIRD_SIZE,
            "start_y": START_Y,
            "pipe_w": PIPE_W,
            "pipe_spacing": PIPE_SPACING,
            "spawn_x": SPAWN_X,
            "gap_margin": GAP_MARGIN,
            "obs_decimals": OBS_DECIMALS,
            "max_ticks": self.max_ticks,
            "pipe_seed": self.pipe_seed,
            "rng": "mulberry32",
            "conventions": self.conventions,
        }

    # --- gymnasium API -----------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._rng = Mulberry32(self.pipe_seed if seed is None else seed)
        p = self.physics
        self._gravity, self._drag, self._flap = p["gravity"], p["drag"], p["flap"]
        self._speed, self._gap = p["pipe_speed"], p["gap"]
        self._next_event = 0
        self._next_event_at = self.schedule[0][0] if self.schedule else -1
        self._y = self._prev_y = START_Y
        self._vy = 0.0
        self._tick = 0
        self._score = 0
        self._cause: str | None = None
        self._done = False
        self._pipes = []
        self._spawn()
        return self._observation(), {"tick": 0, "score": 0}

    def step(self, action: str):
        if action == "flap":
            flap = True
        elif action == "noop":
            flap = False
        else:
            self.action_space.check(action)   # raises, listing the valid names
        if self._done:
            raise RuntimeError("the episode has ended; call reset() first")
        reward = self._advance(flap)
        cause = self._cause
        terminated = cause is not None
        truncated = not terminated and self.max_ticks is not None and self._tick >= self.max_ticks
        self._done = terminated or truncated
        info = {"tick": self._tick, "score": self._score,
                "end": cause if terminated else ("cap" if truncated else None)}
        return self._observation(), float(reward), terminated, truncated, info

    # --- physics -----------------------------------------------------------------
    def _advance(self, flap: bool) -> int:
        """One tick of physics without building a state; returns the points scored."""
        tick = self._tick
        if tick == self._next_event_at:
            self._fire_events(tick)
        vy = self._flap if flap else self._vy
        vy = vy + self._gravity - self._drag * vy
        if vy > VY_LIMIT:
            vy = VY_LIMIT
        elif vy < -VY_LIMIT:
            vy = -VY_LIMIT
        self._prev_y = self._y
        self._y = y = self._y + vy
        self._vy = vy
        self._tick = tick + 1

        pipes = self._pipes
        speed = self._speed
        for p in pipes:
            p.x -= speed
        while pipes and pipes[0].x < -PIPE_W:
            del pipes[0]
        if not pipes or SCREEN_W - pipes[-1].x >= PIPE_SPACING:
            self._spawn()

        points = 0
        for p in pipes:
            if not p.scored and p.x + PIPE_W < BIRD_X:
                p.scored = True
                points += 1
        self._score += points

        if y - BIRD_HALF <= 0:
            self._cause = "ceiling"
        elif y + BIRD_HALF >= FLOOR_Y:
            self._cause = "ground"
        else:
            top, bottom = y - BIRD_HALF, y + BIRD_HALF
            for p in pipes:
                if (BIRD_X + BIRD_HALF > p.x and BIRD_X - BIRD_HALF < p.x + PIPE_W
                        and (top < p.gap_top or bottom > p.gap_bottom)):
                    self._cause = "pipe"
                    break
        return points

    def _fire_events(self, tick: int) -> None:
        events = self.schedule
        i = self._next_event
        while i < len(events) and events[i][0] == tick:
            for name, value in events[i][1].items():
                setattr(self, _PHYSICS_ATTR[name], value)
            i += 1
        self._next_event = i
        self._next_event_at = events[i][0] if i < len(events) else -1

    def _spawn(self) -> None:
        gap = self._gap
        centre = GAP_MARGIN + gap / 2 + self._rng.random() * (FLOOR_Y - 2 * GAP_MARGIN - gap)
        self._pipes.append(_Pipe(centre - gap / 2, centre + gap / 2))

    # --- state -------------------------------------------------------------------
    def _observation(self) -> dict[str, Any]:
        boxes, sizes, vels = [], [], []
        dx = -round(self._speed, OBS_DECIMALS)
        w = _PIPE_W
        for p in self._pipes:
            cx = round(p.x + _PIPE_HALF_W, OBS_DECIMALS)
            boxes += ([cx, p.top_y], [cx, p.bottom_y])
            sizes += ([w, p.top_h], [w, p.bottom_h])
            vels += ([dx, 0.0], [dx, 0.0])
        return {
            "bird": [[_BIRD_CX, round(self._y, OBS_DECIMALS)]],
            "bird_size": [[_BIRD_W, _BIRD_W]],
            "bird_velocity": [[0.0, round(self._y - self._prev_y, OBS_DECIMALS)]],
            "pipe": boxes,
            "pipe_size": sizes,
            "pipe_velocity": vels,
            "ground": [[_WALL_CX, _GROUND_CY]],
            "ground_size": [[_WALL_W, _WALL_H]],
            "ground_velocity": [[0.0, 0.0]],
            "ceiling": [[_WALL_CX, _CEILING_CY]],
            "ceiling_size": [[_WALL_W, _WALL_H]],
            "ceiling_velocity": [[0.0, 0.0]],
            "score": [self._score],
            "won": False,
            "lost": self._cause is not None,
        }

    # --- rendering ---------------------------------------------------------------
    def render(self):
        """An RGB image (SCREEN_H, SCREEN_W, 3) in ``rgb_array`` mode; None otherwise."""
        if self.render_mode != "rgb_array":
            return None
        img = np.empty((SCREEN_H, SCREEN_W, 3), dtype=np.uint8)
        img[:] = SKY_RGB
        for p in self._pipes:
            x0, x1 = max(int(p.x), 0), min(int(p.x + PIPE_W), SCREEN_W)
            if x0 < x1:
                img[: int(p.gap_top), x0:x1] = PIPE_RGB
                img[int(p.gap_bottom): FLOOR_Y, x0:x1] = PIPE_RGB
        img[FLOOR_Y:] = GROUND_RGB
        y0 = min(max(int(self._y - BIRD_HALF), 0), SCREEN_H)
        y1 = min(max(int(self._y + BIRD_HALF), 0), SCREEN_H)
        img[y0:y1, int(BIRD_X - BIRD_HALF): int(BIRD_X + BIRD_HALF)] = BIRD_RGB
        return img


# What the prompts say about the game; its end reasons (info["end"]) in the feedback's words.
FACTS = GameFacts(
    mission="You control the bird. Stay alive as long as you can and get the highest score you can.",
    player="bird",
    end_words=end_words({
        "ceiling": "ended when the bird hit the ceiling",
        "ground": "ended when the bird hit the ground",
        "pipe": "ended when the bird hit a pipe",
    }),
)

register(EnvSpec(
    name="flappy",
    family="flappy",
    summary="The paper's Flappy Bird (pure Python): flap through pipe gaps; +1 per pipe passed.",
    actions=ACTIONS,
    options={
        "variant": f"a dynamics change of the transfer study: one of {', '.join(VARIANTS)} (default None, the base game)",
        **{name: f"physics override, applied on top of the variant: {PHYSICS_DOC[name]} "
                 f"(default {value})" for name, value in PHYSICS.items()},
        "schedule": "mid-episode changes [(at_tick, {param: value}), ...], firing when the tick "
                    "counter equals at_tick, i.e. from tick at_tick+1 on (default none)",
        "max_ticks": f"episode cap in ticks; reaching it truncates; None for no cap (default {MAX_TICKS})",
        "pipe_seed": f"mulberry32 seed for the pipe gaps, used by reset(seed=None) (default {PIPE_SEED})",
        "render_mode": "None or 'rgb_array' (default None)",
        "conventions": "'c2c' (default) or 'reference': the same game under both (it already matches the "
                       "reference implementation)",
    },
    factory=FlappyBird,
    variants=tuple(VARIANTS),
    facts=FACTS,
))
