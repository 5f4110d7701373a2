"""Tests of the OCAtari games (c2c/envs/atari.py) against the wrapped OCAtari objects."""
from __future__ import annotations

import json
from collections import defaultdict

import numpy as np
import pytest

from c2c.envs import make, spec
from c2c.envs import atari  # noqa: F401  (registers the Atari names)

SIX = ("pong", "spaceinvaders", "asterix", "breakout", "fishingderby", "freeway")
META = ("score", "won", "lost")


def _centre(o) -> list:
    return [o.x + o.w / 2, o.y + o.h / 2]


def _objects_by_key(env) -> dict[str, list]:
    """OCAtari's present objects (NoObject slots dropped), grouped by lowercased category."""
    groups = defaultdict(list)
    for obj in env.ocatari.objects:
        if obj:
            groups[obj.category.lower()].append(obj)
    return groups


def _check_schema(state: dict) -> None:
    json.dumps(state)
    assert type(state["score"]) is list and len(state["score"]) == 1
    assert type(state["score"][0]) is int
    assert type(state["won"]) is bool and type(state["lost"]) is bool
    for key, value in state.items():
        assert key == key.lower()
        if key in META:
            continue
        assert type(value) is list
        if key.endswith("_orientation"):
            assert all(type(v) is int for v in value)
            continue
        for pair in value:
            assert type(pair) is list and len(pair) == 2
            assert all(type(v) in (int, float) for v in pair)
    entities = [k for k in state if k not in META and not k.rpartition("_")[2]
                in ("size", "velocity", "orientation")]
    for key in entities:
        assert len(state[key + "_size"]) == len(state[key]) == len(state[key + "_velocity"])


def _check_against_ocatari(env, state: dict) -> None:
    """Every present OCAtari object is in the state, as its centre and size, in order."""
    groups = _objects_by_key(env)
    for key, objs in groups.items():
        assert state[key] == [_centre(o) for o in objs], key
        assert state[key + "_size"] == [[o.w, o.h] for o in objs], key
    for key in state:
        if key not in META and "_" not in key:
            assert len(state[key]) == len(groups.get(key, [])), key


def _snapshot(env) -> list:
    """OCAtari's object list as (object, its centre now or None); objects mutate in place."""
    return [(o, _centre(o) if o else None) for o in env.ocatari.objects]


def _expected_velocities(before: list, now: list) -> dict[int, list]:
    """The velocity each present object should have, by id: its centre minus the same
    instance's previous centre, the instance found by identity or, when OCAtari re-created
    it, in the same slot (same class, old object gone); [0, 0] for a new instance."""
    was = {id(o): c for o, c in before if o}
    now_ids = {id(o) for o in now}
    expected = {}
    for slot, obj in enumerate(now):
        if not obj:
            continue
        old = was.get(id(obj))
        if old is None and slot < len(before):
            prior = before[slot][0]
            if prior and type(prior) is type(obj) and id(prior) not in now_ids:
                old = was[id(prior)]
        c = _centre(obj)
        expected[id(obj)] = [c[0] - old[0], c[1] - old[1]] if old else [0.0, 0.0]
    return expected


@pytest.mark.parametrize("name", SIX)
def test_state_schema_centres_and_velocities(name):
    env = make(name)
    state, info = env.reset()
    assert info["tick"] == 0 and state["score"] == [0]
    assert all(v == [0.0, 0.0] for k in state if k.endswith("_velocity") for v in state[k])
    names = env.action_space.names
    moved = 0
    for t in range(60):
        _check_schema(state)
        _check_against_ocatari(env, state)
        before = _snapshot(env)
        state, _, terminated, truncated, info = env.step(names[(t // 3) % len(names)])
        assert info["tick"] == t + 1
        expected = _expected_velocities(before, env.ocatari.objects)
        for key, objs in _objects_by_key(env).items():
            assert state[key + "_velocity"] == [expected[id(o)] for o in objs], key
            moved += sum(v != [0.0, 0.0] for v in state[key + "_velocity"])
        if terminated or truncated:
            break
    _check_schema(state)
    _check_against_ocatari(env, state)
    assert moved > 0, "nothing moved, so the velocity check proved nothing"
    env.close()


def test_repeat_inside_ale_equals_stepping_frame_by_frame():
    """One decision = 3 ALE frames; positions and summed rewards match a frame-by-frame run."""
    from ocatari.core import OCAtari

    env = make("pong")
    frames = OCAtari("PongNoFrameskip-v4", mode="ram", hud=False, obs_mode="ori",
                     create_buffer_stacks=[], obs_type="ram")
    state, _ = env.reset()
    frames.reset(seed=42)
    rng = np.random.default_rng(1)
    for name in rng.choice(env.action_space.names, size=400):
        state, reward, *_ = env.step(str(name))
        summed = sum(frames.step(env.ale_action(str(name)))[1] for _ in range(3))
        assert reward == summed
        for key, category in (("player", "Player"), ("ball", "Ball"), ("enemy", "Enemy")):
            assert state[key] == [_centre(o) for o in frames.objects
                                  if o and o.category == category], key
    assert env.ocatari._ale.getEpisodeFrameNumber() == 3 * 400
    assert state["score"][0] < 0          # a point was played within the comparison
    env.close()
    frames.close()


@pytest.mark.parametrize("name", ("spaceinvaders", "asterix"))
def test_same_seed_same_actions_same_states(name):
    env = make(name)
    actions = [str(a) for a in np.random.default_rng(2).choice(env.action_space.names, 60)]

    def run(seed):
        states = [env.reset(seed=seed)[0]]
        states += [env.step(a)[0] for a in actions]
        return json.dumps(states)

    first = run(None)                      # reset() reseeds with 42
    assert run(42) == first
    assert run(None) == first
    env.close()


def test_pong_actions_move_the_paddle():
    env = make("pong")
    assert env.action_space.names == ("noop", "up", "down")
    assert [env.ale_action(a) for a in ("noop", "up", "down")] == [0, 2, 3]
    state, _ = env.reset()
    for _ in range(5):
        state = env.step("down")[0]
    y0 = state["player"][0][1]
    for _ in range(6):
        state = env.step("up")[0]
    y1 = state["player"][0][1]
    for _ in range(6):
        state = env.step("down")[0]
    assert y1 < y0 and state["player"][0][1] > y1
    assert state["player"][0][0] > 80     # our paddle is the right one
    env.close()


def test_invalid_action_lists_valid_names():
    env = make("breakout")
    env.reset()
    with pytest.raises(ValueError, match="noop, fire, right, left"):
        env.step("jump")
    env.close()


def test_pong_score_is_own_minus_opponent():
    env = make("pong")
    env.reset()
    reward = 0.0
    while reward == 0.0:
        state, reward, terminated, truncated, info = env.step("noop")
        assert not (terminated or truncated)
    assert reward == -1.0 and state["score"] == [-1] and info["score"] == -1
    assert not state["lost"]              # one point is not the game
    env.close()


def test_pong_stall_stop():
    env = make("pong", stall_limit=10)
    env.reset()
    for tick in range(1, 11):
        state, reward, terminated, truncated, info = env.step("noop")
        assert reward == 0.0
    assert truncated and not terminated and info["end"] == "stall" and tick == 10
    assert not state["won"] and not state["lost"]
    with pytest.raises(RuntimeError):
        env.step("noop")
    env.close()


@pytest.mark.parametrize("name, policy", [
    ("breakout", lambda t: "fire" if t == 0 else "noop"),
    ("spaceinvaders", lambda t: "noop"),
])
def test_episode_ends_at_first_life_lost(name, policy):
    env = make(name)
    _, info = env.reset()
    lives = info["lives"]
    assert lives > 1
    for t in range(env.max_decisions):
        state, _, terminated, truncated, info = env.step(policy(t))
        if terminated or truncated:
            break
    assert terminated and info["end"] == "life_lost"
    assert info["lives"] == lives - 1 and state["lost"] and not state["won"]
    env.close()


def test_asterix_moving_objects_have_velocities():
    env = make("asterix")
    env.reset()
    player_dx, others, ocatari_dx = [], [], []
    for _ in range(60):
        state = env.step("right")[0]
        player_dx.append(state["player_velocity"][0][0])
        others += [v for key in ("enemy", "consumable") for v in state[key + "_velocity"]]
        ocatari_dx += [(o.dx, o.dy) for o in env.ocatari.objects
                       if o and o.category in ("Enemy", "Consumable")]
    assert max(player_dx) > 0
    assert sum(v != [0.0, 0.0] for v in others) > len(others) / 2
    assert set(ocatari_dx) == {(0, 0)}    # OCAtari re-creates these objects every frame
    env.close()


def test_fallback_game_by_name():
    s = spec("kangaroo")
    assert s.family == "atari" and "fire" in s.actions and len(s.actions) == 18
    env = make("kangaroo", max_decisions=5)
    state, _ = env.reset()
    assert "player" in state
    for action in ("noop", "fire", "right", "left", "up"):
        state, _, terminated, truncated, info = env.step(action)
    assert truncated and not terminated and info["end"] == "cap"
    assert env.protocol()["end_rule"] == "game_over"
    _check_schema(state)
    _check_against_ocatari(env, state)
    env.close()
    with pytest.raises(KeyError):
        spec("notanatarigame")


def test_render_and_protocol():
    env = make("freeway", render_mode="rgb_array", sticky_actions=0.25)
    env.reset()
    env.step("up")
    frame = env.render()
    assert frame.shape == (210, 160, 3) and frame.dtype == np.uint8
    assert env.ocatari._ale.getFloat("repeat_action_probability") == 0.25
    protocol = env.protocol()
    json.dumps(protocol)
    assert protocol["env_id"] == "FreewayNoFrameskip-v4"
    assert (protocol["frameskip"], protocol["max_decisions"], protocol["reset_seed"]) == (3, 3000, 42)
    env.close()
    plain = make("pong")
    plain.reset()
    assert plain.render() is None
    assert plain.protocol()["max_decisions"] == 50_000
    assert plain.protocol()["stall_limit"] == 3_000
    plain.close()
