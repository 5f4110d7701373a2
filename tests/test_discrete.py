"""The discrete revision loop with deterministic scripted replies."""
from __future__ import annotations

import json

import pytest

from c2c.discrete import Config, Revision, build_prompt, champion_key
from c2c.feedback import abridge_state, flatten, most_changing
from c2c.llm import LLM, CassetteStore, Response
from c2c.memo import Memo
from c2c.schema import OBJECT_API_TEXT
from conftest import TinyEnv

CHASE = """```python
def policy(state):
    o = objects(state)
    b, p = o.get("ball"), o.get("player")
    if b is None or p is None:
        return "noop"
    lead = b.x + b.dx * {lead}
    return "right" if lead > p.x + 1 else ("left" if lead < p.x - 1 else "noop")
```"""
STILL = "```python\ndef policy(state):\n    return 'noop'\n```"
INVALID = "```python\ndef policy(state):\n    return 'jump' if state['ball'][0][0] % 2 == 0 else 'noop'\n```"
CRASH_AT_ONCE = "```python\ndef policy(state):\n    return state['paddle'][0]\n```"
PROSE = "I would move the paddle towards the ball, anticipating its motion."
IMPORT_OS = "```python\nimport os\ndef policy(state):\n    return 'noop'\n```"


class Script:
    name = "anthropic"

    def __init__(self, replies):
        self.replies, self.prompts = list(replies), []

    def __call__(self, request):
        self.prompts.append(request.messages[0]["content"])
        text = self.replies[len(self.prompts) - 1]
        return Response(text, "end_turn", {"input_tokens": len(request.messages[0]["content"]) // 4,
                                           "output_tokens": len(text) // 4}, request.model), 0.0


def run(tmp_path, replies, episodes=None, memo=None):
    script = Script(replies)
    config = Config(game="tiny", episodes=episodes or len(replies), seed=7)
    llm = LLM("record", CassetteStore(tmp_path / "cassettes"), script)
    rec = Revision(config, llm, tmp_path / "run", env_factory=lambda: TinyEnv(60), memo=memo,
                   progress=False).run()
    return rec, script


def test_one_call_per_episode_and_revision_of_the_latest(tmp_path):
    rec, script = run(tmp_path, [CHASE.format(lead=0), CHASE.format(lead=2), STILL])
    assert rec.totals["calls"] == 3 == len(rec.episodes) == len(script.prompts)
    assert "(none yet" in script.prompts[0]
    # each revision prompt shows the program that played the previous episode
    assert "b.dx * 0" in script.prompts[1] and "b.dx * 2" in script.prompts[2]
    assert [e["program"] for e in rec.episodes] == [1, 2, 3]
    assert rec["status"] == "complete"


def test_reply_without_code_counts_and_the_previous_program_plays(tmp_path):
    rec, script = run(tmp_path, [CHASE.format(lead=1), PROSE, STILL])
    ep1, ep2 = rec.episodes[0], rec.episodes[1]
    assert ep2["reply_failure"] and "no ```python code block" in ep2["reply_failure"]
    assert ep2["program"] == ep1["program"] and ep2["score"] == ep1["score"]
    assert rec.programs[ep2["exchange"] + 1]["error"]            # the failed reply is recorded
    assert "your previous reply could not be used" in script.prompts[2]
    assert rec.totals["calls"] == 3


def test_program_that_crashes_at_once_is_a_failed_reply(tmp_path):
    rec, script = run(tmp_path, [CRASH_AT_ONCE, CHASE.format(lead=0)])
    assert "KeyError: 'paddle'" in rec.episodes[0]["reply_failure"]
    assert rec.episodes[0]["program"] == 0                        # the stand-in played
    assert rec.episodes[0]["fallbacks"] == 0 and rec.episodes[0]["ticks"] == 60
    assert "KeyError: 'paddle'" in script.prompts[1]


def test_rejected_program_reason_reaches_the_next_prompt(tmp_path):
    rec, script = run(tmp_path, [IMPORT_OS, STILL])
    assert "`import os` is not allowed" in script.prompts[1]


def test_invalid_actions_are_counted_and_shown(tmp_path):
    rec, script = run(tmp_path, [INVALID, STILL])
    ep = rec.episodes[0]
    assert 0 < ep["fallbacks"] < ep["ticks"]
    assert ep["errors"][0]["kind"] == "invalid_action" and "'jump'" in ep["errors"][0]["message"]
    assert f"played {ep['fallbacks']} times" in script.prompts[1] and "'jump'" in script.prompts[1]


def test_regression_note_and_champion_banking(tmp_path):
    rec, script = run(tmp_path, [CHASE.format(lead=1), STILL, CHASE.format(lead=1), STILL])
    scores = [e["score"] for e in rec.episodes]
    assert scores[0] > scores[1]
    assert "REGRESSION" not in script.prompts[1]
    assert "REGRESSION" in script.prompts[2] and "episode 1" in script.prompts[2]
    ch = rec["champion"]
    assert ch["episode"] == 0 and ch["score"] == scores[0]          # a tie later does not replace it
    assert ch["calls"] == 1 and ch["env_steps_before"] == 0
    assert [e["champion"] for e in rec.episodes] == [True, False, False, False]


def test_env_steps_before_champion(tmp_path):
    rec, _ = run(tmp_path, [STILL, CHASE.format(lead=1)])
    assert rec["champion"]["episode"] == 1
    assert rec["champion"]["env_steps_before"] == rec.episodes[0]["env_steps"] == 60
    assert rec.totals["env_steps_before_champion"] == 60


def test_champion_key_orders_score_then_ticks_then_fewer_fallbacks():
    from c2c.rollout import Episode
    a = Episode(seed=0, score=3, ticks=10, fallbacks=0)
    assert champion_key(a) > champion_key(Episode(seed=0, score=2, ticks=99, fallbacks=0))
    assert champion_key(a) > champion_key(Episode(seed=0, score=3, ticks=9, fallbacks=0))
    assert champion_key(a) > champion_key(Episode(seed=0, score=3, ticks=10, fallbacks=1))
    assert champion_key(a) > champion_key(Episode.stopped_before_play(0, "killed", "time limit"))


def test_resume_repeats_no_work(tmp_path):
    replies = [CHASE.format(lead=0), CHASE.format(lead=1), STILL]
    memo = Memo(tmp_path / "memo")
    first, script = run(tmp_path, replies, memo=memo)
    again, script2 = run(tmp_path, replies, memo=memo)     # same cassette store: every call is a hit
    assert script2.prompts == []
    assert [e["score"] for e in again.episodes] == [e["score"] for e in first.episodes]


def test_prompt_carries_everything_the_method_needs():
    state, _ = TinyEnv().reset(seed=0)
    text = build_prompt(game="pong", actions=("noop", "up", "down"), fallback="noop", controller=None,
                        transitions=None, raw_state=state)
    for piece in (OBJECT_API_TEXT.splitlines()[3], "noop, up, down", '"ball": [[', "MISSION:",
                  "You control the player's paddle", "def policy(state):", "fallback action `noop`",
                  "CURRENT CONTROLLER:", "OBSERVED TRANSITIONS"):
        assert piece in text, piece
    assert "__" not in text.replace("__init__", "")             # every placeholder filled


def test_raw_state_is_abridged_to_about_1500_characters():
    big = {"alien": [[i, i] for i in range(200)], "alien_size": [[8, 8]] * 200, "score": [0], "won": False, "lost": False}
    text = abridge_state(big)
    assert len(text) < 1700 and "abridged" in text


def test_feedback_columns_are_the_most_changing():
    rows = [{"state": {"ball": [[i, 5]], "player": [[1, i % 2]], "score": [0]}} for i in range(10)]
    assert flatten(rows[3]["state"]) == {"ball.x": 3, "ball.y": 5, "player.x": 1, "player.y": 1}
    assert most_changing(rows, 2) == ["ball.x", "player.y"]


def _shipped_discrete_runs():
    from pathlib import Path

    from c2c.runs import RunRecord
    root = Path(__file__).resolve().parents[1] / "fixtures" / "runs"
    return [p.parent for p in sorted(root.glob("*/run.json")) if RunRecord.load(p)["kind"] == "discrete"]


@pytest.mark.parametrize("run", _shipped_discrete_runs(), ids=lambda p: p.name)
def test_every_shipped_run_rebuilds_its_first_request_and_has_every_cassette(run):
    """The first prompt is rebuilt from the run's protocol byte for byte (so its key), and every
    exchange of the run is in the shipped store: `c2c replay RUN` can replay it offline."""
    from c2c import prompts
    from c2c.envs import make
    from c2c.llm import Request
    from c2c.runs import RunRecord
    rec = RunRecord.load(run)
    p = rec["protocol"]
    config = Config(**{k: p[k] for k in Config.__dataclass_fields__ if k in p})
    env = make(config.game, **config.env_options)
    raw_state, _ = env.reset(seed=config.seed)
    prompt = build_prompt(game=config.game, actions=tuple(env.action_space.names),
                          fallback=prompts.facts(config.game).fallback, controller=None, transitions=None,
                          raw_state=raw_state)
    env.close()
    first = Request.user(prompt, model=config.model, max_tokens=config.max_tokens, sample=config.sample)
    assert first.key == rec["exchanges"][0]["key"]
    store = CassetteStore()
    assert all(store.path(e["key"]).is_file() for e in rec["exchanges"])
    assert rec["status"] == "complete" and len(rec["exchanges"]) == len(rec.episodes) == config.episodes


def test_an_episode_round_trips_through_its_json_form():
    from c2c.rollout import Episode
    ep = Episode(seed=3, score=2, total_return=2.5, ticks=7, truncated=1, end="cap", fallbacks=1,
                 errors=[{"kind": "exception", "first_tick": 0, "count": 1, "message": "boom"}],
                 last=[{"tick": 6, "action": "noop"}])
    d = ep.to_dict()
    assert d["return"] == 2.5 and d["env_steps"] == 7 and d["truncated"] is True
    assert Episode.from_dict(json.loads(json.dumps(d))) == ep
    killed = Episode.stopped_before_play(3, "killed", "x" * 100_000)
    assert killed.ticks is None and killed.env_steps is None and len(killed.stopped["message"]) < 2_000
