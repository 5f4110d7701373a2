"""conventions="reference": the reference implementation's observations, rules and object API.

Each rule of reference-facts section 2a is checked on real OCAtari frames, beside
c2c's own convention on the same emulator; the object API of the reference on
hand-made states; and the runner's part (probe call, reported score) on real
episodes in the sandbox.
"""
from __future__ import annotations

import json

import pytest

from c2c import sandbox
from c2c.envs import make
from c2c.rollout import play_contained
from c2c.schema import Obj, ReferenceObj, objects, objects_for, reference_objects

ocatari = pytest.importorskip("ocatari")

SIX = ("pong", "spaceinvaders", "asterix", "breakout", "fishingderby", "freeway")


def _present(env) -> list:
    from ocatari.ram.game_objects import NoObject
    return [o for o in env.ocatari.objects if not isinstance(o, NoObject)]


def _pair(game: str, actions: list[str]):
    """The same game under both conventions, played with the same actions; yields (c2c, reference) states."""
    c2c_env, ref_env = make(game), make(game, conventions="reference")
    a, _ = c2c_env.reset()
    b, _ = ref_env.reset()
    yield a, b, c2c_env, ref_env
    for action in actions:
        a = c2c_env.step(action)[0]
        b = ref_env.step(action)[0]
        yield a, b, c2c_env, ref_env


def test_option_is_checked_and_recorded():
    with pytest.raises(ValueError, match="conventions must be one of 'c2c', 'reference'"):
        make("pong", conventions="paper")
    assert make("pong").protocol()["conventions"] == "c2c"
    assert make("freeway", conventions="reference").protocol()["conventions"] == "reference"


@pytest.mark.parametrize("game", SIX)
def test_reference_states_are_plain_json(game):
    env = make(game, conventions="reference")
    state, _ = env.reset()
    for _ in range(30):
        state = env.step(env.action_space.names[-1])[0]
    json.loads(json.dumps(state))
    assert state["won"] is False and type(state["score"][0]) is int
    assert not any(k.endswith("_orientation") for k in state)


def test_positions_are_top_left_corners_not_centres():
    """Breakout: the paddle (and ball, once served) at the same emulator frame in both conventions."""
    compared = 0
    for a, b, _, ref_env in _pair("breakout", ["fire"] * 3 + ["right"] * 30):
        for key in ("player", "ball"):
            if key in b and key in a and len(a[key]) == len(b[key]) == 1:
                (x, y), (w, h) = b[key][0], b[key + "_size"][0]
                assert type(x) is float and type(y) is float
                assert a[key][0] == [x + w / 2, y + h / 2]            # c2c: the centre of the same box
                assert a[key][0] != b[key][0]
                compared += 1
    assert compared > 30


def test_velocity_is_the_last_frame_not_the_decision():
    """Pong: the reference's ball velocity is OCAtari's one-frame dx, dy; c2c's spans the decision's 3 frames."""
    differed = 0
    previous_centre = None
    for a, b, _, ref_env in _pair("pong", ["noop"] * 120):
        ball = [o for o in _present(ref_env) if o.category == "Ball"]
        if not ball or "ball" not in b or not a.get("ball"):
            previous_centre = None
            continue
        assert b["ball_velocity"] == [[ball[-1].dx, ball[-1].dy]]
        if previous_centre is not None:
            c2c_v = a["ball_velocity"][0]
            assert c2c_v == [a["ball"][0][0] - previous_centre[0], a["ball"][0][1] - previous_centre[1]]
            if c2c_v != b["ball_velocity"][0]:
                differed += 1
        previous_centre = a["ball"][0]
    assert differed > 10


@pytest.mark.parametrize("game", ("spaceinvaders", "breakout", "asterix", "fishingderby"))
def test_generic_games_zero_velocity_in_the_reset_state_only(game):
    env = make(game, conventions="reference")
    state, _ = env.reset()
    velocity_keys = [k for k in state if k.endswith("_velocity")]
    assert velocity_keys
    assert all(v == [0, 0] for k in velocity_keys for v in state[k])
    nonzero = False
    for _ in range(60):
        state = env.step(env.action_space.names[-1])[0]
        by_key = {}
        for o in _present(env):
            by_key.setdefault(o.__class__.__name__.lower(), []).append([o.dx, o.dy])
        for key, velocities in by_key.items():
            assert state[key + "_velocity"] == velocities          # OCAtari's own dx, dy, in list order
            nonzero = nonzero or any(v != [0, 0] for v in velocities)
    assert nonzero


def test_pong_keeps_one_object_per_category_and_its_reset_velocity():
    env = make("pong", conventions="reference")
    state, _ = env.reset()
    assert state["player_velocity"] == [[140, 96]]                  # not zeroed: OCAtari's dx at reset
    assert "ball" not in state and "enemy" not in state              # absent for the first decisions
    seen = set()
    for _ in range(200):
        state = env.step("up")[0]
        for key, value in state.items():
            if isinstance(value, list) and key not in ("score", "enemy_score"):
                assert len(value) == 1, (key, value)
                seen.add(key)
        last = {}
        for o in _present(env):
            last[o.__class__.__name__.lower()] = o                      # the last instance wins
        for key, o in last.items():
            assert state[key] == [[float(o.x), float(o.y)]]
    assert {"player", "ball", "enemy"} <= seen


def test_pong_score_is_own_points_and_the_episode_score_their_difference():
    env = make("pong", conventions="reference")
    env.reset()
    for _ in range(400):
        state, reward, terminated, truncated, info = env.step("noop")
        if state["enemy_score"][0] > 0:
            break
    assert state["enemy_score"][0] >= 1 and state["score"] == [0]
    assert info["score"] == state["score"][0] - state["enemy_score"][0] < 0


def test_freeway_sorts_by_y_then_x_and_rounds_decision_velocities():
    env = make("freeway", conventions="reference")
    state, _ = env.reset()
    assert all(v == [0.0, 0.0] for v in state["car_velocity"])
    wrapped = moved = 0
    for _ in range(80):
        before = state
        state = env.step("up")[0]
        for key in ("car", "chicken"):
            positions = state[key]
            assert positions == sorted(positions, key=lambda p: (p[1], p[0]))
            expected = sorted(([float(o.x), float(o.y)] for o in _present(env)
                               if o.__class__.__name__.lower() == key), key=lambda p: (p[1], p[0]))
            assert positions == expected
            for p, q, v in zip(positions, before[key], state[key + "_velocity"]):
                assert v == [round(p[0] - q[0], 1), round(p[1] - q[1], 1)]
                moved += v != [0.0, 0.0]
                wrapped += abs(v[0]) > 100                               # a car wrapping around the screen
    assert moved > 100 and wrapped >= 1


def test_c2c_conventions_are_unchanged_by_the_option():
    a, _ = make("breakout").reset()
    b, _ = make("breakout", conventions="c2c").reset()
    assert a == b


def test_flappy_accepts_the_option_and_is_the_same_game():
    a, b = make("flappy"), make("flappy", conventions="reference")
    assert a.reset(seed=3)[0] == b.reset(seed=3)[0]
    done = False
    while not done:
        sa, *_, ta, ua, _ = a.step("noop")
        sb, *_, tb, ub, _ = b.step("noop")
        assert sa == sb
        done = ta or ua
    assert b.protocol()["conventions"] == "reference"
    assert not hasattr(b, "object_api")                                  # programs keep c2c's object API


# --- the reference's object API -------------------------------------------------------------

def _state():
    return {"a": [[10.0, 10.0]], "a_size": [[4, 4]], "a_velocity": [[0, 0]],
            "b": [[14.0, 10.0], [30.0, 10.0]], "b_size": [[4, 4]], "b_velocity": [[-1, 0], [2, 0]],
            "_hidden": [[1, 1]], "enemy_score": [3], "score": [1], "won": False, "lost": False}


def test_reference_touches_is_strict():
    a, b = reference_objects(_state()).get("a"), reference_objects(_state()).get("b")
    assert isinstance(a, ReferenceObj) and isinstance(a, Obj)
    assert not a.touches(b)                        # |dx| = 4 = (4 + 4) / 2: touching, not overlapping
    assert objects(_state()).get("a").touches(objects(_state()).get("b"))   # c2c's test is <=
    assert a.touches(b, margin=0.5)


def test_reference_approaching_counts_only_the_other_velocity():
    objs = reference_objects(_state())
    a, near, far = objs.get("a"), *objs.all("b")
    assert a.approaching(near) and not a.approaching(far)
    assert not near.approaching(a)                 # a stands still: c2c would say True (relative velocity)
    assert objects(_state()).get("b").approaching(objects(_state()).get("a"))
    assert a.past(far) and not a.past(near)


def test_reference_categories_and_missing_fields():
    objs = reference_objects({"p": [[1, 2], [3, 4]], "p_size": [[5, 6]], "q_velocity": [[1, 1]],
                              "q": [[0, 0]], "x_orientation": [[1, 2]], "bad": [[1, 2], "no"],
                              "_private": [[0, 0]], "enemy_score": [2], "score": [0]})
    assert objs.categories() == ["p", "q", "x_orientation"]
    second = objs.all("p")[1]
    assert (second.w, second.h, second.dx, second.dy) == (0, 0, 0, 0)
    assert objs.get("q").dx == 1 and objs.get("bad") is None and objs.get("_private") is None
    assert objs_for_names() == ("objects", "reference_objects")


def objs_for_names():
    return objects_for("c2c").__name__, objects_for("reference").__name__


def test_objects_for_rejects_unknown_conventions():
    with pytest.raises(ValueError, match="unknown conventions"):
        objects_for("paper")


# --- the runner ---------------------------------------------------------------------------

FIRST_CALL_RAISES = '''
calls = 0

def policy(state):
    global calls
    calls += 1
    if calls == 1:
        raise ValueError("first call")
    return "noop"
'''

READS_THE_API = '''
def policy(state):
    objs = objects({"a": [[0, 0]], "a_size": [[2, 2]], "b": [[2, 0]], "b_size": [[2, 2]]})
    return "down" if objs.get("a").touches(objs.get("b")) else "up"   # strict in the reference, <= in c2c
'''


def _episode(source: str, conventions: str, cap: int = 40):
    env = make("pong", conventions=conventions, max_decisions=cap)
    return play_contained(source, lambda: env, seed=42, fallback="noop", limits=sandbox.Limits(time_s=60))


def test_the_reference_calls_the_policy_once_before_the_episode():
    c2c_ep, ref_ep = _episode(FIRST_CALL_RAISES, "c2c"), _episode(FIRST_CALL_RAISES, "reference")
    assert c2c_ep.fallbacks == 1 and c2c_ep.errors[0]["first_tick"] == 0
    assert ref_ep.fallbacks == 0 and ref_ep.errors == []     # the probe's failure is discarded
    assert ref_ep.ticks == c2c_ep.ticks == 40


def test_programs_find_the_object_api_of_the_conventions():
    c2c_ep, ref_ep = _episode(READS_THE_API, "c2c"), _episode(READS_THE_API, "reference")
    assert {r["action"] for r in ref_ep.last} == {"up"}
    assert {r["action"] for r in c2c_ep.last} == {"down"}
