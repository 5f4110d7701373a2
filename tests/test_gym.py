"""Gymnasium conventions: every c2c env is a registered id, its spec is set, StateDict checks the schema."""
from __future__ import annotations

import gymnasium as gym
import pytest

from c2c.envs import gym_id, make, specs
from c2c.envs.spaces import StateDict


def test_every_name_is_a_gymnasium_id():
    for s in specs():
        assert gym_id(s.name) in gym.registry, s.name


def test_gym_make_builds_the_same_env_without_wrappers():
    env = gym.make("c2c/flappy-v0", max_ticks=50)
    assert type(env).__name__ == "FlappyBird" and env.spec.id == "c2c/flappy-v0"
    assert env.spec.kwargs == {"max_ticks": 50}
    mine = make("flappy", max_ticks=50)
    assert mine.spec.id == "c2c/flappy-v0" and mine.spec.kwargs == {"max_ticks": 50}
    assert env.reset(seed=1)[0] == mine.reset(seed=1)[0]


def test_gym_make_halfcheetah():
    pytest.importorskip("mujoco")
    env = gym.make("c2c/halfcheetah-v0")
    state, _ = env.reset(seed=0)
    assert env.spec.id == "c2c/halfcheetah-v0" and "rootz" in state


def test_gym_make_passes_options_and_refuses_unknown_ones():
    pytest.importorskip("ocatari")
    env = gym.make("c2c/pong-v0", conventions="reference")
    assert env.unwrapped.conventions == "reference" and env.spec.kwargs == {"conventions": "reference"}
    with pytest.raises(TypeError, match="has no option"):
        gym.make("c2c/pong-v0", colour="red")


def test_state_dict_contains_checks_the_schema():
    space = StateDict()
    good = {"ball": [[1.0, 2.0]], "ball_size": [[2, 4]], "ball_velocity": [[0, -1.5]],
            "ball_orientation": [3], "score": [0], "enemy_score": [2], "won": False, "lost": True}
    assert space.contains(good)
    for bad in ({"ball": [[1.0]]}, {"ball": [[1.0, "2"]]}, {"ball": [[True, 2]]}, {"ball": (1, 2)},
                {"score": 3}, {"score": [1, 2]}, {"won": 0}, {1: [[0, 0]]}, {"ball_orientation": [[1, 2]]}, []):
        assert not space.contains(bad), bad


@pytest.mark.parametrize("game", ["flappy", "pong", "breakout"])
def test_every_state_an_env_gives_is_in_its_space(game):
    if game != "flappy":
        pytest.importorskip("ocatari")
    for conventions in ("c2c", "reference"):
        env = make(game, conventions=conventions)
        state, _ = env.reset()
        assert env.observation_space.contains(state)
        for _ in range(40):
            state, *_, terminated, truncated, _ = env.step(env.action_space.names[-1])
            assert env.observation_space.contains(state), state
            if terminated or truncated:
                break


def test_every_env_states_its_cap():
    from c2c.discrete import episode_cap
    assert episode_cap(make("flappy")) == 20_000 and episode_cap(make("flappy", max_ticks=None)) is None
    assert episode_cap(gym.make("c2c/flappy-v0", max_ticks=9)) == 9
    if pytest.importorskip("mujoco"):
        assert episode_cap(make("reacher", max_steps=7)) == 7 and episode_cap(make("halfcheetah")) == 1000


def test_game_facts_live_on_the_env_spec():
    from c2c import prompts
    from c2c.envs import GENERIC_MISSION, spec
    games = [s for s in specs() if s.family != "mujoco"]
    assert {s.name for s in games} >= {"flappy", "pong", "breakout", "freeway"}
    for s in games:
        assert s.facts is not None and s.facts.fallback in s.actions, s.name
        assert s.facts.end_words["cap"] == "reached the episode cap"
        assert prompts.facts(s.name) is s.facts
    assert spec("freeway").facts.player == "chicken" and spec("flappy").facts.player == "bird"
    assert "pipe" in spec("flappy").facts.end_words and "pipe" not in spec("pong").facts.end_words
    assert "life_lost" in spec("breakout").facts.end_words
    assert all(s.facts is None for s in specs() if s.family == "mujoco")
    with pytest.raises(ValueError, match="not a discrete game"):
        prompts.facts("hopper")
    assert prompts.facts("not-a-registered-game").mission == GENERIC_MISSION   # a user's own env


def test_feedback_tells_the_end_in_the_games_own_words():
    from c2c.envs import spec
    from c2c.feedback import episode_feedback
    from c2c.rollout import Episode
    ep = Episode(seed=None, score=3, total_return=3.0, ticks=40, end="pipe", terminated=True, lost=True,
                 fallbacks=0)
    flappy = spec("flappy").facts
    first = episode_feedback(ep, number=1, champion=None, player="bird", end_words=flappy.end_words)
    assert "40 ticks, ended when the bird hit a pipe." in first
    generic = episode_feedback(ep, number=1, champion=None, player="bird")
    assert "40 ticks, lost." in generic


def test_c2c_envs_shows_each_games_facts(capsys):
    from c2c import cli
    assert cli.main(["envs"]) == 0
    out = capsys.readouterr().out
    assert "mission (the prompt's): You control the chicken. Get the highest score you can." in out
    assert out.count("fallback action: noop") == sum(1 for s in specs() if s.facts is not None)
