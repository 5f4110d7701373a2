"""Flappy Bird against numbers worked out by hand from the reference facts (section 1).

Base physics: GRAV 1.15, DRAG 0, FLAP -11.5, |vy| <= 15, start y 252, floor 536, bird
half-extent 13, pipes 58 wide spawned at x 478 moving 4.2 px/tick, gap 168.
"""
from __future__ import annotations

import json
import random
import warnings

import numpy as np
import pytest

from c2c.envs.flappy import VARIANTS, FlappyBird, Mulberry32
from c2c.schema import objects

BASE = {"gravity": 1.15, "drag": 0.0, "flap": -11.5, "pipe_speed": 4.2, "gap": 168.0}
# The transfer study's table, written out again here (not read from the module).
TABLE = {
    "heavy": {"gravity": 1.725},
    "drag": {"drag": 0.2},
    "narrow": {"gap": 120.0},
    "floaty": {"flap": -7.0},
    "moon": {"gravity": 0.575, "flap": -6.9},
    "fast": {"pipe_speed": 6.3},
    "inverted": {"gravity": -1.15, "flap": 11.5},
}
SHIFT = [[500, {"gravity": 1.725}]]
ROUNDING = 0.05 + 1e-9          # observation values are rounded to 0.1


def keep_alive(state: dict) -> str:
    """Flap when the bird's next bottom edge would come within 22 px of the next gap's floor."""
    objs = objects(state)
    bird = objs.get("bird")
    bottoms = [p for p in objs.all("pipe")[1::2] if p.right > bird.left]   # top, bottom per pipe
    floor = bottoms[0].top if bottoms else objs.get("ground").top
    return "flap" if bird.bottom + bird.dy > floor - 22 else "noop"


def play(env, policy, ticks, seed=None):
    """Reset, then step ``policy`` up to ``ticks`` times; returns (states, rewards, last step)."""
    state, _ = env.reset(seed=seed)
    states, rewards, last = [state], [], None
    for _ in range(ticks):
        last = env.step(policy(state))
        state = last[0]
        states.append(state)
        rewards.append(last[1])
        if last[2] or last[3]:
            break
    return states, rewards, last


def bird_y(state):
    return state["bird"][0][1]


# --- physics by hand ---------------------------------------------------------------

def test_free_fall_hits_the_ground_on_tick_25():
    # No flaps: vy_n = 1.15 n until the clamp (1.15 * 14 = 16.1 > 15), so for n <= 13
    # y_n = 252 + 1.15 * n(n+1)/2; y_13 = 252 + 1.15 * 91 = 356.65. Then y_{13+k} = 356.65 + 15k.
    # Ground when y + 13 >= 536, i.e. y >= 523: k = 11 gives 521.65 (alive), k = 12 gives
    # 536.65, so the collision is on tick 13 + 12 = 25.
    env = FlappyBird()
    states, _, (state, reward, terminated, truncated, info) = play(env, lambda s: "noop", 100)
    assert len(states) - 1 == 25 and info["tick"] == 25
    assert terminated and not truncated and info["end"] == "ground"
    assert state["lost"] is True and state["won"] is False
    assert bird_y(states[13]) == pytest.approx(356.65, abs=ROUNDING)
    assert bird_y(states[24]) == pytest.approx(521.65, abs=ROUNDING)
    assert bird_y(states[25]) == pytest.approx(536.65, abs=ROUNDING)
    assert states[14]["bird_velocity"] == [[0.0, 15.0]]          # clamped


def test_one_flap_apex():
    # Flap on tick 1 from vy = 0 at y = 252: vy_t = -11.5 + 1.15 t, so
    # y_t = 252 - 11.5 t + 1.15 t(t+1)/2. vy_10 = 0, so the apex is reached on tick 9 and held
    # on tick 10: y_9 = 252 - 103.5 + 51.75 = 200.25 = y_10 = 252 - 115 + 63.25.
    env = FlappyBird()
    actions = iter(["flap"] + ["noop"] * 19)
    states, _, _ = play(env, lambda s: next(actions), 20)
    ys = [bird_y(s) for s in states]
    assert ys[1] == pytest.approx(241.65, abs=ROUNDING)           # 252 - 10.35
    assert ys[9] == pytest.approx(200.25, abs=ROUNDING)
    assert ys[10] == pytest.approx(200.25, abs=ROUNDING)
    assert min(ys) == min(ys[9], ys[10])
    assert ys[8] > ys[9] + 1 and ys[11] > ys[10] + 1             # 201.4 before, 201.4 after
    assert states[10]["bird_velocity"][0][1] == 0.0


def test_flapping_every_tick_hits_the_ceiling_on_tick_24():
    # Every tick vy = -11.5 + 1.15 = -10.35, so y_n = 252 - 10.35 n. Ceiling when y - 13 <= 0:
    # y_23 = 13.95 (alive), y_24 = 3.6, so tick 24.
    env = FlappyBird()
    states, _, (state, _, terminated, _, info) = play(env, lambda s: "flap", 100)
    assert info["tick"] == 24 and terminated and info["end"] == "ceiling"
    assert bird_y(states[23]) == pytest.approx(13.95, abs=ROUNDING)
    assert bird_y(state) == pytest.approx(3.6, abs=ROUNDING)


def test_hovering_under_the_first_gap_hits_the_pipe_on_tick_85():
    # The first gap is [207.05, 375.05] (see the mulberry32 test); a bird held near y = 450
    # is below it. The boxes first overlap when 110 + 13 > x = 478 - 4.2 n, i.e. n > 84.52.
    env = FlappyBird()
    _, _, (_, _, terminated, _, info) = play(
        env, lambda s: "flap" if bird_y(s) + s["bird_velocity"][0][1] > 450 else "noop", 200)
    assert terminated and info == {"tick": 85, "score": 0, "end": "pipe"}


def test_first_pipe_scores_on_tick_102():
    # The first pipe's right edge is 478 + 58 - 4.2 n; it passes x = 110 when 4.2 n > 426,
    # i.e. n > 101.43, so on tick 102.
    env = FlappyBird()
    states, rewards, _ = play(env, keep_alive, 110)
    assert rewards.index(1.0) + 1 == 102
    assert sum(rewards[:101]) == 0 and sum(rewards) == 1
    assert states[101]["score"] == [0] and states[102]["score"] == [1]


def test_survives_the_cap_with_score_311():
    # Pipe k (from 0) spawns at tick 64 k (268.8 px / 4.2) and scores at tick 64 k + 102;
    # 64 k + 102 <= 20000 for k = 0..310: 311 pipes.
    env = FlappyBird()
    states, rewards, (state, _, terminated, truncated, info) = play(env, keep_alive, 30_000)
    assert len(states) - 1 == 20_000
    assert truncated and not terminated and info["end"] == "cap"
    assert info == {"tick": 20_000, "score": 311, "end": "cap"} and sum(rewards) == 311
    assert state["score"] == [311] and state["lost"] is False
    with pytest.raises(RuntimeError):
        env.step("noop")


def test_max_ticks_option():
    env = FlappyBird(max_ticks=50)
    states, _, (_, _, terminated, truncated, info) = play(env, keep_alive, 100)
    assert info["tick"] == 50 and truncated and not terminated
    uncapped = FlappyBird(max_ticks=None)
    _, _, (_, _, terminated, truncated, info) = play(uncapped, keep_alive, 20_010)
    assert info["tick"] == 20_010 and not truncated and not terminated


# --- randomness ------------------------------------------------------------------

def _int32(v: int) -> int:
    v &= 0xFFFFFFFF
    return v - (1 << 32) if v & 0x80000000 else v


def _js_mulberry32(a: int):
    """mulberry32 as its JavaScript source reads, with JS's signed int32 semantics emulated."""
    a = _int32(a)                                         # a |= 0
    while True:
        a = _int32(a + 0x6D2B79F5)                        # a = a + 0x6D2B79F5 | 0
        t = _int32((a ^ ((a & 0xFFFFFFFF) >> 15)) * (1 | a))          # Math.imul(a ^ a >>> 15, 1 | a)
        t = _int32(t + _int32((t ^ ((t & 0xFFFFFFFF) >> 7)) * (61 | t))) ^ t
        yield ((t ^ ((t & 0xFFFFFFFF) >> 14)) & 0xFFFFFFFF) / 4294967296


# mulberry32(42), first six outputs, printed by Node.js running the generator's JS source.
NODE_MULBERRY32_42 = [0.6011037519201636, 0.44829055899754167, 0.8524657934904099,
                      0.6697340414393693, 0.17481389874592423, 0.5265925421845168]


def test_mulberry32_matches_javascript():
    js = _js_mulberry32(42)
    assert [next(js) for _ in range(6)] == NODE_MULBERRY32_42
    for seed in (0, 1, 7, 2**31 - 1, 2**32 - 1, 123456789):
        ours, ref = Mulberry32(seed), _js_mulberry32(seed)
        assert [ours.random() for _ in range(200)] == [next(ref) for _ in range(200)]


def gap_centres(env, n, seed=None):
    """Gap centres of the first n pipes: pipe k spawns at x 478 on tick 64 k (268.8 / 4.2)."""
    centres = []
    state, info = env.reset(seed=seed)
    while True:
        if info["tick"] % 64 == 0:
            assert state["pipe"][-1][0] == 478 + 29                      # the newest pipe
            top_h, bottom_h = state["pipe_size"][-2][1], state["pipe_size"][-1][1]
            centres.append((top_h + (536 - bottom_h)) / 2)
            if len(centres) == n:
                return centres
        state, _, terminated, truncated, info = env.step(keep_alive(state))
        assert not (terminated or truncated)


def test_gap_centres_follow_mulberry32_42():
    # centre = 70 + 168/2 + u (536 - 140 - 168) = 154 + 228 u, one draw per pipe; pipe k
    # spawns at tick 64 k. First: 154 + 228 * 0.60110375 = 291.05.
    centres = gap_centres(FlappyBird(), 5)
    for got, u in zip(centres, NODE_MULBERRY32_42):
        assert got == pytest.approx(154 + 228 * u, abs=ROUNDING)


# --- determinism -------------------------------------------------------------------

def test_same_seed_same_states():
    rng = random.Random(3)
    actions = [rng.choice(["flap", "noop", "noop", "noop"]) for _ in range(300)]

    def run(env, seed):
        state, _ = env.reset(seed=seed)
        out = [state]
        for a in actions:
            state, _, terminated, truncated, _ = env.step(a)
            out.append(state)
            if terminated or truncated:
                break
        return out

    a, b = FlappyBird(), FlappyBird()
    assert run(a, 5) == run(b, 5)
    assert run(a, None) == run(b, 42) == run(FlappyBird(pipe_seed=42), None)
    assert run(a, 5)[0] != run(a, 6)[0]                         # the first gap differs


def test_every_reset_reseeds_the_pipes():
    env = FlappyBird()
    first = gap_centres(env, 3)
    assert gap_centres(env, 3) == first                          # reset(seed=None): seed 42 again
    other = gap_centres(env, 3, seed=7)
    assert other != first and gap_centres(env, 3) == first       # back to pipe_seed 42
    assert gap_centres(FlappyBird(pipe_seed=7), 3) == other


# --- variants ------------------------------------------------------------------------

def first_ticks(env):
    """(dy after one noop, dy after one flap, pipe dx, gap height, first gap centre)."""
    state, _ = env.reset()
    noop = env.step("noop")[0]
    env.reset()
    flap = env.step("flap")[0]
    top_h, bottom_h = state["pipe_size"][0][1], state["pipe_size"][1][1]
    gap = (536 - bottom_h) - top_h
    moved = noop["pipe"][0][0] - state["pipe"][0][0]
    assert noop["pipe_velocity"][0] == [pytest.approx(moved, abs=2 * ROUNDING), 0.0]
    return (noop["bird_velocity"][0][1], flap["bird_velocity"][0][1], moved, gap,
            top_h + gap / 2)


@pytest.mark.parametrize("name", sorted(TABLE))
def test_variant_changes_exactly_what_it_names(name):
    base, variant = FlappyBird().protocol(), FlappyBird(variant=name).protocol()
    changed = {k: v for k, v in variant.items() if base[k] != v and k != "variant"}
    assert changed == TABLE[name] and variant["variant"] == name

    p = {**BASE, **TABLE[name]}
    g, d, f, speed, gap = p["gravity"], p["drag"], p["flap"], p["pipe_speed"], p["gap"]
    noop_dy, flap_dy, moved, got_gap, centre = first_ticks(FlappyBird(variant=name))
    assert noop_dy == pytest.approx(g, abs=ROUNDING)                     # vy 0 + g - d * 0
    assert flap_dy == pytest.approx(f + g - d * f, abs=ROUNDING)
    assert moved == pytest.approx(-speed, abs=2 * ROUNDING)
    assert got_gap == pytest.approx(gap, abs=2 * ROUNDING)
    u = NODE_MULBERRY32_42[0]
    assert centre == pytest.approx(70 + gap / 2 + u * (536 - 140 - gap), abs=2 * ROUNDING)


def test_variants_are_data_and_named_in_the_spec():
    assert sorted(VARIANTS) == sorted([*TABLE, "shift"])
    with pytest.raises(ValueError) as err:
        FlappyBird(variant="lunar")
    assert all(name in str(err.value) for name in VARIANTS)


def test_overrides_apply_on_top_of_the_variant():
    proto = FlappyBird(variant="moon", flap=-8.0, gap=150).protocol()
    assert (proto["gravity"], proto["flap"], proto["gap"]) == (0.575, -8.0, 150.0)
    with pytest.raises(ValueError, match="gravity"):
        FlappyBird(schedule=[(10, {"gravty": 2.0})])


def test_shift_changes_gravity_from_tick_501():
    # at_tick = 500 fires when the counter (ticks already taken) is 500: on the 501st tick.
    base_states, _, _ = play(FlappyBird(), keep_alive, 520)
    actions = [keep_alive(s) for s in base_states[:-1]]

    def replay(env):
        out = [env.reset()[0]]
        for a in actions:
            out.append(env.step(a)[0])
        return out

    shifted = replay(FlappyBird(variant="shift"))
    assert shifted[:501] == base_states[:501]
    # On tick 501 vy gets 1.725 instead of 1.15 (drag 0), whatever the action: dy is 0.575 larger.
    dy_base, dy_shift = base_states[501]["bird_velocity"][0][1], shifted[501]["bird_velocity"][0][1]
    assert dy_shift - dy_base == pytest.approx(0.575, abs=2 * ROUNDING)
    assert FlappyBird(variant="shift").protocol()["schedule"] == SHIFT
    assert replay(FlappyBird(schedule=[(500, {"gravity": 1.725})])) == shifted


def test_schedule_at_tick_0_acts_on_the_first_tick():
    env = FlappyBird(schedule=[(0, {"gravity": 2.0}), (1, {"gravity": 3.0})])
    env.reset()
    assert env.step("noop")[0]["bird_velocity"][0][1] == 2.0     # vy = 0 + 2
    assert env.step("noop")[0]["bird_velocity"][0][1] == 5.0     # vy = 2 + 3
    env.reset()                                                  # reset restores gravity
    env2 = FlappyBird(schedule=[(5, {"gravity": 2.0})])
    env2.reset()
    assert env2.step("noop")[0]["bird_velocity"][0][1] == pytest.approx(1.15, abs=ROUNDING)


# --- schema, API -------------------------------------------------------------------------

def _check_schema(state):
    entities = ["bird", "pipe", "ground", "ceiling"]
    assert set(state) == {*entities, *(f"{e}_{f}" for e in entities for f in ("size", "velocity")),
                          "score", "won", "lost"}
    for e in entities:
        n = len(state[e])
        for key in (e, f"{e}_size", f"{e}_velocity"):
            assert len(state[key]) == n
            for pair in state[key]:
                assert type(pair) is list and len(pair) == 2
                assert all(type(v) in (int, float) for v in pair)
                assert all(abs(v * 10 - round(v * 10)) < 1e-6 for v in pair)   # 0.1 grid
    assert type(state["score"]) is list and len(state["score"]) == 1 and type(state["score"][0]) is int
    assert state["won"] is False and type(state["lost"]) is bool
    assert json.loads(json.dumps(state)) == state


def test_state_schema():
    env = FlappyBird()
    state, info = env.reset()
    assert info == {"tick": 0, "score": 0}
    _check_schema(state)
    # At reset: one pipe, off-screen right at x 478, box centres (507, gap_top/2) and
    # (507, (gap_bottom + 536)/2); the gap is [207.05, 375.05].
    assert state["bird"] == [[110.0, 252.0]] and state["bird_size"] == [[26.0, 26.0]]
    assert state["bird_velocity"] == [[0.0, 0.0]]
    assert state["pipe"][0] == [507.0, pytest.approx(103.5, abs=ROUNDING)]
    assert state["pipe"][1] == [507.0, pytest.approx(455.55, abs=ROUNDING)]
    assert state["pipe_velocity"] == [[-4.2, 0.0], [-4.2, 0.0]]
    assert state["ground"] == [[210.0, 546.0]] and state["ground_size"] == [[420.0, 20.0]]
    assert state["ceiling"] == [[210.0, -10.0]] and state["ceiling_size"] == [[420.0, 20.0]]
    assert state["ground_velocity"] == state["ceiling_velocity"] == [[0.0, 0.0]]
    assert env.observation_space.contains(state)

    states, _, _ = play(env, keep_alive, 400)
    for s in states[1:]:
        _check_schema(s)
        xs = [p[0] for p in s["pipe"]]
        assert xs == sorted(xs) and xs[0::2] == xs[1::2]                  # x order, top then bottom
        for (cx, cy), (w, h) in zip(s["pipe"][0::2], s["pipe_size"][0::2]):
            assert w == 58.0 and cy - h / 2 == pytest.approx(0, abs=2 * ROUNDING)     # top pipe from y 0
        for (cx, cy), (w, h) in zip(s["pipe"][1::2], s["pipe_size"][1::2]):
            assert cy + h / 2 == pytest.approx(536, abs=2 * ROUNDING)                # bottom to the floor
    # Pipe k lives from tick 64 k until 478 - 4.2 n < -58 (n = 128 ticks later), when pipe k + 2
    # spawns: never more than two pipes at once.
    assert max(len(s["pipe"]) for s in states) == 4


def test_invalid_action_lists_valid_names():
    env = FlappyBird()
    env.reset()
    for bad in ("jump", 0, None):
        with pytest.raises(ValueError) as err:
            env.step(bad)
        assert "flap" in str(err.value) and "noop" in str(err.value)
    assert env.action_space.names == ("flap", "noop")


def test_protocol_is_json_and_complete():
    proto = FlappyBird().protocol()
    assert json.loads(json.dumps(proto)) == proto
    expected = {**BASE, "vy_limit": 15, "screen_w": 420, "screen_h": 600, "floor_y": 536,
                "bird_x": 110, "bird_size": 26, "start_y": 252.0, "pipe_w": 58, "pipe_spacing": 210,
                "spawn_x": 478, "gap_margin": 70, "max_ticks": 20_000, "pipe_seed": 42,
                "schedule": [], "variant": None}
    assert {k: proto[k] for k in expected} == expected


def test_render():
    env = FlappyBird(render_mode="rgb_array")
    play(env, keep_alive, 80)
    img = env.render()
    assert img.shape == (600, 420, 3) and img.dtype == np.uint8
    y = int(env.unwrapped._y)
    assert not np.array_equal(img[y, 110], img[y, 20])                 # bird vs sky
    assert not np.array_equal(img[590, 200], img[5, 5])                 # ground strip vs sky
    assert FlappyBird().render() is None


def test_registered_as_flappy():
    from c2c.envs import make, spec

    s = spec("flappy")
    assert s.family == "flappy" and s.actions == ("flap", "noop")
    assert sorted(s.variants) == sorted(VARIANTS)
    assert {"variant", *BASE, "schedule", "max_ticks", "pipe_seed", "render_mode"} <= set(s.options)
    env = make("flappy", variant="heavy", max_ticks=10)
    assert env.protocol()["gravity"] == 1.725 and env.protocol()["max_ticks"] == 10


def test_gymnasium_env_checker():
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")      # "no spec" notice: the env is built without gym.make
        check_env(FlappyBird(render_mode="rgb_array"), skip_render_check=False)
