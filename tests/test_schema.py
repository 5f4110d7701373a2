"""Tests for the object API in c2c.schema, on hand-made states."""
import copy
import json
import math
import re

import pytest

from c2c import schema
from c2c.schema import (ENTITY_SUFFIXES, META_KEYS, OBJECT_API_TEXT, Obj, Objects, objects,
                        split_key)


def pong_state():
    return {
        "player": [[140.0, 100.0]], "player_size": [[4, 16]], "player_velocity": [[0, 2]],
        "enemy": [[16.0, 90.0]], "enemy_size": [[4, 16]], "enemy_velocity": [[0, -1]],
        "ball": [[80.0, 120.5]], "ball_size": [[2, 4]], "ball_velocity": [[2, -1]],
        "score": [3], "won": False, "lost": False,
    }


def flappy_state():
    """A bird and two pipes (top and bottom box each), as the Flappy env reports them."""
    return {
        "bird": [[110, 252.0]], "bird_size": [[26, 26]], "bird_velocity": [[0, 1.2]],
        "pipe": [[300.0, 80.0], [300.0, 420.0], [568.8, 100.0], [568.8, 440.0]],
        "pipe_size": [[58, 160], [58, 232], [58, 200], [58, 192]],
        "pipe_velocity": [[-4.2, 0], [-4.2, 0], [-4.2, 0], [-4.2, 0]],
        "ground": [[210, 546]], "ground_size": [[420, 20]], "ground_velocity": [[0, 0]],
        "ceiling": [[210, -10]], "ceiling_size": [[420, 20]], "ceiling_velocity": [[0, 0]],
        "score": [0], "won": False, "lost": False,
    }


def oriented_state():
    return {
        "player": [[50, 60]], "player_size": [[8, 10]], "player_orientation": [3],
        "enemy_missile": [[10, 10], [90, 90]], "enemy_missile_size": [[1, 4], [1, 4]],
        "enemy_missile_velocity": [[0, 3], [0, 3]], "enemy_missile_orientation": [0],
        "score": [120], "won": True, "lost": False,
    }


# --- keys -----------------------------------------------------------------------------------

@pytest.mark.parametrize("key, expected", [
    ("ball", ("ball", None)),
    ("ball_velocity", ("ball", "velocity")),
    ("ball_size", ("ball", "size")),
    ("ball_orientation", ("ball", "orientation")),
    ("enemy_missile", ("enemy_missile", None)),
    ("enemy_missile_size", ("enemy_missile", "size")),
    ("enemy_missile_velocity", ("enemy_missile", "velocity")),
    ("score", ("score", None)),
    ("player_score", ("player_score", None)),
    ("size", ("size", None)),
    ("_size", ("_size", None)),
])
def test_split_key(key, expected):
    assert split_key(key) == expected


def test_constants():
    assert ENTITY_SUFFIXES == ("size", "velocity", "orientation")
    assert META_KEYS == ("score", "won", "lost")


# --- the collection -------------------------------------------------------------------------

def test_pong_get_and_fields():
    objs = objects(pong_state())
    assert isinstance(objs, Objects)
    ball = objs.get("ball")
    assert isinstance(ball, Obj)
    assert (ball.category, ball.index) == ("ball", 0)
    assert (ball.x, ball.y, ball.w, ball.h, ball.dx, ball.dy) == (80.0, 120.5, 2, 4, 2, -1)
    assert ball.orientation is None
    assert objs.get("player").y == 100.0
    assert objs.get("nothing") is None
    assert objs.all("nothing") == []


def test_meta_keys_and_fields_are_not_objects():
    objs = objects(pong_state())
    for key in ("score", "won", "lost", "ball_size", "ball_velocity", "player_size"):
        assert objs.get(key) is None
        assert objs.all(key) == []
    assert objs.categories() == ["player", "enemy", "ball"]
    assert len(objs) == 3
    assert [o.category for o in objs] == ["player", "enemy", "ball"]


def test_meta_properties():
    objs = objects(pong_state())
    assert (objs.score, objs.won, objs.lost) == (3, False, False)
    objs = objects(oriented_state())
    assert (objs.score, objs.won, objs.lost) == (120, True, False)
    objs = objects({})
    assert (objs.score, objs.won, objs.lost) == (0, False, False)
    assert objects({"score": []}).score == 0
    assert objects({"score": ["x"]}).score == 0
    assert objects({"score": 7}).score == 7
    with pytest.raises(AttributeError):
        objs.score = 5


def test_flappy_pipes_are_instances_in_order():
    objs = objects(flappy_state())
    pipes = objs.all("pipe")
    assert [p.index for p in pipes] == [0, 1, 2, 3]
    assert [(p.x, p.y) for p in pipes] == [(300.0, 80.0), (300.0, 420.0),
                                           (568.8, 100.0), (568.8, 440.0)]
    assert pipes[3].h == 192 and pipes[3].dx == -4.2
    assert objs.get("pipe") is pipes[0]
    assert len(objs) == 7
    assert objs.categories() == ["bird", "pipe", "ground", "ceiling"]
    order = [(o.category, o.index) for o in objs]
    assert order == [("bird", 0), ("pipe", 0), ("pipe", 1), ("pipe", 2), ("pipe", 3),
                     ("ground", 0), ("ceiling", 0)]


def test_all_returns_a_new_list():
    objs = objects(flappy_state())
    pipes = objs.all("pipe")
    pipes.clear()
    assert len(objs.all("pipe")) == 4


def test_categories_with_underscores_and_orientation():
    objs = objects(oriented_state())
    assert objs.categories() == ["player", "enemy_missile"]
    missiles = objs.all("enemy_missile")
    assert [(m.x, m.y, m.w, m.h, m.dx, m.dy) for m in missiles] == [
        (10, 10, 1, 4, 0, 3), (90, 90, 1, 4, 0, 3)]
    # the orientation list is shorter than the positions list: padded with None
    assert [m.orientation for m in missiles] == [0, None]
    assert objs.get("player").orientation == 3
    assert objs.get("enemy") is None
    assert objs.get("missile") is None
    assert objs.get("enemy_missile_size") is None


def test_empty_state():
    objs = objects({})
    assert len(objs) == 0
    assert list(objs) == []
    assert objs.categories() == []
    assert objs.get("ball") is None
    assert objs.all("ball") == []
    assert objs.nearest(None) is None
    assert repr(objs) == "Objects()"


def test_category_with_empty_list_is_absent():
    objs = objects({"ball": [], "ball_size": [], "player": [[1, 2]]})
    assert objs.get("ball") is None
    assert objs.categories() == ["player"]


def test_missing_and_short_size_and_velocity_pad_with_zero():
    state = {
        "alien": [[10, 20], [30, 40], [50, 60]],
        "alien_size": [[8, 6]],
        "bullet": [[5, 5]],
    }
    aliens = objects(state).all("alien")
    assert [(a.w, a.h) for a in aliens] == [(8, 6), (0, 0), (0, 0)]
    assert [(a.dx, a.dy) for a in aliens] == [(0, 0), (0, 0), (0, 0)]
    bullet = objects(state).get("bullet")
    assert (bullet.w, bullet.h, bullet.dx, bullet.dy, bullet.orientation) == (0, 0, 0, 0, None)
    assert (bullet.left, bullet.right, bullet.top, bullet.bottom) == (5, 5, 5, 5)


def test_malformed_entries_are_skipped():
    state = {
        "car": [[1, 2], [3], "ab", None, [True, 4], [5, "6"], (7, 8), [9, 10, 11], [12.5, 13]],
        "car_size": [[2, 2], [2, 2], [2, 2], [2, 2], [2, 2], [2, 2], "xy", [1, [2]], [4, 4]],
        "car_velocity": [[1, 1], None, [1, 1], [1, 1], [1, 1], [1, 1], [1, 1], [1, 1], [1]],
        "car_orientation": [1, 2, 3, 4, 5, 6, "left", 8, True],
        "truck": 5,
        "bus": {"x": 1},
        "chicken": [[1.0, 2.0]], "chicken_size": "big", "chicken_velocity": None,
        "score": "many",
    }
    objs = objects(state)
    cars = objs.all("car")
    # indices refer to positions in the state's list, so fields stay aligned
    assert [c.index for c in cars] == [0, 6, 8]
    assert [(c.x, c.y) for c in cars] == [(1, 2), (7, 8), (12.5, 13)]
    assert [(c.w, c.h) for c in cars] == [(2, 2), (0, 0), (4, 4)]
    assert [(c.dx, c.dy) for c in cars] == [(1, 1), (1, 1), (0, 0)]
    assert [c.orientation for c in cars] == [1, None, None]
    assert objs.get("truck") is None and objs.get("bus") is None
    chicken = objs.get("chicken")
    assert (chicken.w, chicken.h, chicken.dx, chicken.dy) == (0, 0, 0, 0)
    assert objs.categories() == ["car", "chicken"]
    assert objs.score == 0


def test_other_real_number_types_are_accepted():
    from fractions import Fraction
    import numpy as np
    state = {"ball": [[np.float64(1.5), Fraction(5, 2)]], "ball_size": [[np.float32(2), 4]]}
    ball = objects(state).get("ball")
    assert (ball.x, ball.y, ball.w, ball.h) == (1.5, 2.5, 2, 4)


# Odd values for one field of one instance. get() has a shortcut for a category of one
# instance; whatever the input, it must give exactly what the general reader (_build) gives.
_ODD = [[3, 4], (3.5, 4.5), [3.0, 4], [True, 4], [3, False], [None, 1], "ab", [1], [1, 2, 3], None, 7,
        {3: 0, 4: 0}, range(3, 5), frozenset((3,)), [[1], 2], 1.5]


def _fields(o):
    return None if o is None else (o.category, o.index, o.x, o.y, o.w, o.h, o.dx, o.dy, o.orientation,
                                   [type(v) for v in (o.x, o.y, o.w, o.h, o.dx, o.dy)], type(o))


@pytest.mark.parametrize("field", ["position", "size", "velocity", "orientation"])
def test_the_shortcut_of_get_agrees_with_the_general_reader(field):
    import numpy as np
    odd = _ODD + [np.array([3, 4]), [np.float64(3), 4], (np.int64(3), 4), np.int8(2)]
    good = {"position": [10.0, 20.0], "size": [4, 6], "velocity": [1.5, -2.0], "orientation": 3}
    checked = 0
    for value in odd + [good[field]]:
        fields = dict(good, **{field: value})
        for outer in (list, tuple):
            for orientations in ([fields["orientation"]], (), "missing"):
                state = {"ball": outer([fields["position"]]), "ball_size": outer([fields["size"]]),
                         "ball_velocity": outer([fields["velocity"]])}
                if orientations != "missing":
                    state["ball_orientation"] = orientations
                built = objects(state)._build("ball")
                expected = _fields(built[0] if built else None)
                for _ in range(2):      # the first build of "ball" in a process skips the shortcut
                    objs = objects(state)
                    assert _fields(objs.get("ball")) == expected, (field, value, outer, orientations)
                    assert [_fields(o) for o in objs.all("ball")] == [_fields(o) for o in built]
                checked += 1
    assert checked == 6 * (len(odd) + 1)


def test_the_shortcut_is_taken_for_an_env_like_state():
    state = pong_state()
    objects(state).get("ball")                      # the category names are now known
    calls = []
    original = Objects._build
    try:
        Objects._build = lambda self, category: calls.append(category) or original(self, category)
        objs = objects(state)
        assert objs.get("ball").x == 80.0 and objs.get("player").y == 100.0
        assert objs.all("enemy")[0].dy == -1
        assert calls == []
        state["ball"].append([1.0, 2.0])            # two instances: the general reader
        assert [b.x for b in objects(state).all("ball")] == [80.0, 1.0] and calls == ["ball"]
    finally:
        Objects._build = original


def test_get_and_all_give_the_same_objects():
    state = flappy_state()
    objs = objects(state)
    bird = objs.get("bird")
    assert objs.all("bird") == [bird] and objs.all("bird")[0] is bird
    pipes = objs.all("pipe")
    assert objs.get("pipe") is pipes[0]
    assert list(objs)[0] is bird and objs.nearest(bird, "pipe") in pipes


def test_state_is_not_mutated():
    for make in (pong_state, flappy_state, oriented_state):
        state = make()
        before = copy.deepcopy(state)
        objs = objects(state)
        list(objs)
        objs.all("pipe")
        objs.nearest(objs.get("player") or objs.get("bird"))
        for o in objs:
            o.x += 100
            o.w = 0
        assert state == before


# --- objects --------------------------------------------------------------------------------

def test_edges_and_distance_by_hand():
    objs = objects(pong_state())
    player, ball = objs.get("player"), objs.get("ball")
    assert (player.left, player.right, player.top, player.bottom) == (138.0, 142.0, 92.0, 108.0)
    assert (ball.left, ball.right, ball.top, ball.bottom) == (79.0, 81.0, 118.5, 122.5)
    assert ball.distance_to(player) == pytest.approx(math.hypot(60.0, 20.5))
    assert player.distance_to(ball) == ball.distance_to(player)
    assert ball.distance_to(None) == math.inf


def test_top_is_smaller_y():
    bird = objects(flappy_state()).get("bird")
    assert bird.top == 239.0 and bird.bottom == 265.0
    assert bird.top < bird.y < bird.bottom


def test_touches():
    a = Obj("a", 0, 0, 0, 10, 10)
    assert a.touches(Obj("b", 0, 8, 8, 10, 10))          # overlap
    assert a.touches(Obj("b", 0, 10, 0, 10, 10))         # shared edge
    assert not a.touches(Obj("b", 0, 13, 0, 10, 10))     # 3 px gap on x
    assert a.touches(Obj("b", 0, 13, 0, 10, 10), margin=3)
    assert not a.touches(Obj("b", 0, 13, 0, 10, 10), margin=2.9)
    assert not a.touches(Obj("b", 0, 0, 13, 10, 10), margin=2)  # gap on y
    assert not a.touches(Obj("b", 0, 13, 13, 10, 10), margin=2)  # both axes must be within
    assert a.touches(Obj("b", 0, 13, 13, 10, 10), margin=3)
    assert not a.touches(None)
    assert a.touches(a)


def test_approaching_and_past_on_crafted_velocities():
    wall = Obj("wall", 0, 100, 0, 10, 10)
    toward = Obj("ball", 0, 50, 0, 4, 4, dx=3, dy=0)
    away = Obj("ball", 0, 50, 0, 4, 4, dx=-3, dy=0)
    beyond = Obj("ball", 0, 150, 0, 4, 4, dx=3, dy=0)
    still = Obj("ball", 0, 50, 0, 4, 4)
    assert toward.approaching(wall) and not toward.past(wall)
    assert not away.approaching(wall) and away.past(wall)
    assert beyond.past(wall) and not beyond.approaching(wall)
    assert not still.approaching(wall) and not still.past(wall)
    # only the relative velocity counts: both moving right at the same speed
    convoy = Obj("wall", 0, 100, 0, 10, 10, dx=3, dy=0)
    assert not toward.approaching(convoy) and not toward.past(convoy)
    # the wall moving onto a resting ball is approaching from either side
    assert still.approaching(Obj("wall", 0, 100, 0, 10, 10, dx=-1))
    assert Obj("wall", 0, 100, 0, 10, 10, dx=-1).approaching(still)
    # perpendicular motion neither closes nor opens the distance
    assert not Obj("ball", 0, 50, 0, dx=0, dy=5).approaching(Obj("wall", 0, 100, 0))
    # moving apart while still overlapping is not past
    overlap = Obj("ball", 0, 98, 0, 4, 4, dx=-3, dy=0)
    assert not overlap.approaching(wall) and overlap.touches(wall) and not overlap.past(wall)
    assert not toward.approaching(None) and not toward.past(None)


def test_pong_ball_approaches_player():
    objs = objects(pong_state())
    ball, player, enemy = objs.get("ball"), objs.get("player"), objs.get("enemy")
    # ball at x=80 moving right (+2) towards the player at x=140, away from the enemy at 16
    # (c_p - c_b) . (v_b - v_p) = (60, -20.5) . (2, -3) = 120 + 61.5 > 0
    assert ball.approaching(player)
    # (c_e - c_b) . (v_b - v_e) = (-64, -30.5) . (2, 0) = -128 < 0
    assert not ball.approaching(enemy) and ball.past(enemy)


def test_nearest_excludes_self():
    objs = objects(flappy_state())
    pipes = objs.all("pipe")
    # pipe 0 (300, 80): pipe 1 is 340 px away, pipe 2 (568.8, 100) hypot(268.8, 20) = 269.5 px
    assert objs.nearest(pipes[0], "pipe") is pipes[2]
    assert objs.nearest(pipes[1], "pipe") is pipes[3]
    bird = objs.get("bird")
    assert objs.nearest(bird, "bird") is None
    # bird (110, 252): pipe 0 hypot(190, 172) = 256.3, pipe 1 hypot(190, 168) = 253.6
    assert objs.nearest(bird, "pipe") is pipes[1]
    assert objs.nearest(bird, "nothing") is None
    # over all categories (ceiling 280.4, ground 310.5 px away)
    assert objs.nearest(bird) is pipes[1]
    # the same instance taken from another collection is excluded too
    other = objects(flappy_state()).get("pipe")
    assert objs.nearest(other, "pipe") is pipes[2]
    assert objs.nearest(None, "pipe") is None


def test_nearest_over_all_categories():
    objs = objects(pong_state())
    player, ball = objs.get("player"), objs.get("ball")
    assert objs.nearest(player) is ball          # 63.4 px away; the enemy is 124.4 px away
    assert objs.nearest(ball) is player          # the enemy is 70.9 px from the ball
    assert objects({"ball": [[1, 1]]}).nearest(objects({"ball": [[1, 1]]}).get("ball")) is None


def test_obj_uses_slots_and_repr():
    ball = objects(pong_state()).get("ball")
    assert not hasattr(ball, "__dict__")
    with pytest.raises(AttributeError):
        ball.colour = "red"
    assert repr(ball) == "Obj(ball[0] x=80 y=120.5 w=2 h=4 dx=2 dy=-1)"
    player = objects(oriented_state()).get("player")
    assert repr(player) == "Obj(player[0] x=50 y=60 w=8 h=10 dx=0 dy=0 orientation=3)"
    assert repr(objects(pong_state())) == "Objects(player: 1, enemy: 1, ball: 1)"


def test_lazy_build_reads_only_requested_categories():
    class CountingDict(dict):
        def __init__(self, *args):
            super().__init__(*args)
            self.asked = []

        def get(self, key, default=None):
            self.asked.append(key)
            return super().get(key, default)

        def __getitem__(self, key):
            self.asked.append(key)
            return super().__getitem__(key)

    for _ in range(2):     # the first build of a category name in a process, then the shortcut
        state = CountingDict(flappy_state())
        objs = objects(state)
        objs.get("bird")
        objs.get("bird")
        assert set(state.asked) == {"bird", "bird_size", "bird_velocity", "bird_orientation"}
        assert len(state.asked) == 4


def test_states_stay_json_serialisable():
    state = oriented_state()
    objects(state).all("enemy_missile")
    assert json.loads(json.dumps(state)) == state


# --- the prompt text ------------------------------------------------------------------------

def _api_names():
    """Public attribute names of Obj and Objects."""
    names = set(Obj.__slots__)
    for cls in (Obj, Objects):
        names |= {n for n in vars(cls) if not n.startswith("_")}
    return names


def test_api_text_mentions_only_existing_names():
    dotted = set(re.findall(r"(?<=[A-Za-z_)\]])\.([A-Za-z_]\w*)", OBJECT_API_TEXT))
    assert dotted, "the text should name attributes as obj.name"
    assert dotted <= _api_names(), dotted - _api_names()
    called = set(re.findall(r"\b([A-Za-z_]\w*)\(", OBJECT_API_TEXT))
    builtins_used = {"len", "policy"}
    for name in called - builtins_used:
        assert name in _api_names() or hasattr(schema, name), name
    assert "objects(state)" in OBJECT_API_TEXT


def test_api_text_covers_every_public_name():
    dotted = set(re.findall(r"(?<=[A-Za-z_)\]])\.([A-Za-z_]\w*)", OBJECT_API_TEXT))
    assert _api_names() <= dotted, _api_names() - dotted
    for word in ("None", "[]", "CENTRE", "DOWNWARD", "margin", "len(objs)", "for o in objs"):
        assert word in OBJECT_API_TEXT


def test_api_text_example_runs():
    """The example fragment, wrapped in a function, runs on a state and returns an action."""
    fragment = OBJECT_API_TEXT.split("Example fragment:\n", 1)[1]
    body = "\n".join("    " + line[2:] for line in fragment.splitlines() if line.strip())
    namespace = {"objects": objects}
    exec("def policy(state):\n" + body, namespace)
    state = pong_state()
    assert namespace["policy"](state) == "down"       # the ball is below the paddle
    state["bullet"] = [[139.0, 95.0]]
    state["bullet_velocity"] = [[0, 4]]
    assert namespace["policy"](state) == "right"      # a bullet closing in on the paddle
    assert namespace["policy"]({}) == "noop"
