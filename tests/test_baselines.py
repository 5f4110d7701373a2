"""Baselines measured in c2c: the random policy, PPO on frames, their storage and command."""
import json
import subprocess
import sys

import numpy as np
import pytest

from c2c import baselines, results

SHIPPED = baselines.BASELINES


def test_random_baseline_is_reproducible_and_varies_only_the_policy():
    a = baselines.random_baseline("breakout", seeds=(0, 1, 2))
    b = baselines.random_baseline("breakout", seeds=(0, 1, 2))
    assert a["scores"] == b["scores"] and a["ticks"] == b["ticks"]          # seeded: the same episodes
    assert a["score"] == sorted(a["scores"])[1] and a["env_steps"] == 0
    assert a["eval_env_steps"] == sum(a["ticks"]) and a["actions"] == ["noop", "fire", "right", "left"]
    assert len(set(a["ticks"])) > 1                                        # different seeds, different play


def test_frames_are_84_by_84_gray_and_the_frame_env_keeps_the_rules():
    screen = np.zeros((210, 160, 3), np.uint8)
    screen[:105] = 255
    g = baselines.gray(screen)
    assert g.shape == (84, 84) and g.dtype == np.uint8 and g[0, 0] == 255 and g[-1, 0] == 0
    env = baselines.frame_env("breakout")
    obs, _ = env.reset()
    assert obs.shape == (1, 84, 84) and env.action_space.n == 4
    done, ticks = False, 0
    while not done:                                  # noop never serves: the episode ends at the cap
        obs, reward, terminated, truncated, info = env.step(0)
        ticks, done = ticks + 1, terminated or truncated
    assert ticks == env.unwrapped.protocol()["max_decisions"] and info["score"] == 0


def test_store_keeps_the_other_baselines_and_load_refuses_a_foreign_file(tmp_path):
    baselines.store("pong", "random", {"score": -21, "env_steps": 0}, "c2c baseline random pong", tmp_path)
    baselines.store("pong", "ppo_100k", {"score": -20, "env_steps": 100_000}, "c2c baseline ppo pong", tmp_path)
    kept = baselines.load("pong", tmp_path)
    assert set(kept) == {"random", "ppo_100k"} and kept["random"]["command"] == "c2c baseline random pong"
    assert baselines.load("asterix", tmp_path) == {}
    (tmp_path / "asterix.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(baselines.BaselineError, match="not a c2c baselines file"):
        baselines.load("asterix", tmp_path)


def test_the_command_refuses_what_it_cannot_measure(tmp_path):
    def run(*args):
        return subprocess.run([sys.executable, "-m", "c2c", "baseline", *args, "--out", str(tmp_path)],
                              capture_output=True, text=True)
    out = run("random", "halfcheetah")
    assert out.returncode == 2 and "raw-observation ARS baseline" in out.stderr
    out = run("random", "nosuchgame")
    assert out.returncode == 2 and "nosuchgame" in out.stderr
    assert list(tmp_path.iterdir()) == []


def test_ppo_says_how_to_install_it_when_missing(monkeypatch):
    import builtins
    real = builtins.__import__

    def no_sb3(name, *a, **kw):
        if name.startswith("stable_baselines3"):
            raise ImportError("no", name="stable_baselines3")
        return real(name, *a, **kw)

    monkeypatch.setattr(builtins, "__import__", no_sb3)
    assert "pip install 'c2c[ppo]'" in baselines.ppo_missing() and "ppo extra" in baselines.ppo_missing()
    with pytest.raises(baselines.BaselineError, match="ppo extra"):
        baselines.train_ppo("breakout", steps=8)


@pytest.mark.skipif(baselines.ppo_missing() is not None, reason="the ppo extra is not installed")
def test_a_short_ppo_training_plays_the_c2c_episodes(tmp_path):
    result = baselines.ppo_baseline("breakout", steps=256, seeds=(0, 1), log=lambda s: None)
    assert result["env_steps"] >= 256 and len(result["scores"]) == 2 and result["policy"] == "CnnPolicy"
    assert result["frames"] == [4, 84, 84] and result["train_s"] > 0


def test_results_show_the_shipped_baselines_per_game():
    result = results.collect()
    for game in results.PAPER_ATARI:
        stored = baselines.load(game)
        assert result["baselines"][game].keys() == stored.keys()
        for name, b in stored.items():
            assert result["baselines"][game][name]["score"] == b["score"]
            assert result["baselines"][game][name]["env_steps"] == b["env_steps"]
    assert all("random" in result["baselines"][g] for g in results.PAPER_ATARI)


def test_a_champion_slower_than_a_millisecond_is_marked_as_searching():
    fast = {"median_s": 2e-6, "p95_s": 5e-6}
    slow = {"median_s": 4e-4, "p95_s": 3e-3}
    timing = {"format": "c2c-reactivity-1", "command": "c2c results --measure-latency", "measured_at": "now",
              "runs": {"pong": {"game": "pong", **fast}, "breakout": {"game": "breakout", **slow}}}
    result = results.collect(reactivity=timing)
    by_name = {r["name"]: r for r in result["discrete"]}
    assert by_name["pong"]["champion"]["decision"]["searches"] is False
    if by_name.get("breakout", {}).get("champion"):
        assert by_name["breakout"]["champion"]["decision"]["searches"] is True
        assert "searches" in results.atari_table(result).split("breakout", 1)[1].splitlines()[0]


@pytest.mark.skipif(baselines.ppo_missing() is not None, reason="the ppo extra is not installed")
def test_a_stopped_ppo_training_continues_from_its_checkpoint(tmp_path, monkeypatch):
    monkeypatch.setenv("C2C_CHECKPOINTS", str(tmp_path))
    real = baselines._checkpointer

    def stopped_after_its_first_checkpoint(folder, every, spent, started, resumed_at):
        callback = real(folder, every, spent, started, resumed_at)
        save = callback._on_rollout_end

        def then_stop():
            save()
            if (folder / "state.json").is_file() and not resumed_at:
                raise KeyboardInterrupt          # as if the session ended here
        callback._on_rollout_end = then_stop
        return callback

    monkeypatch.setattr(baselines, "_checkpointer", stopped_after_its_first_checkpoint)
    with pytest.raises(KeyboardInterrupt):
        baselines.train_ppo("breakout", steps=2048, checkpoint_every=1024, log=lambda s: None)
    folder = baselines.checkpoint_dir("breakout", 2048, 0)
    state = json.loads((folder / "state.json").read_text(encoding="utf-8"))
    assert state["num_timesteps"] == 1024 and state["train_s"] > 0 and (folder / "model.zip").is_file()
    said = []
    model, seconds, resumed_at = baselines.train_ppo("breakout", steps=2048, checkpoint_every=1024, log=said.append)
    assert resumed_at == [1024] and model.num_timesteps == 2048 and seconds > state["train_s"]
    assert "continues from its checkpoint at 1,024 env steps" in said[0]
    assert not folder.exists()                   # a finished training leaves no checkpoint
