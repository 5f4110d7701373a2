"""The baselines a user would pick instead of c2c, measured here on c2c's own games and episode rules.

Two, stored per game in ``fixtures/baselines/<game>.json`` with the command that made them:

``random``
    A uniform random policy over the game's named actions. Episode ``i`` draws its
    actions from ``numpy.random.default_rng(i)``; the env resets exactly as for
    every c2c episode (ALE seed 42, the same episode rule and cap), so the seeds
    vary only the policy. The score is the median over the seeds (10 by default).

``ppo_100k``
    Stable-Baselines3 PPO with ``CnnPolicy`` trained for 100,000 env steps (one
    step = one decision of the c2c env, the action repeated for its frameskip)
    on the CPU, on 84x84 grayscale frames of the ALE screen stacked four deep,
    then evaluated on the same episodes as ``random``: the env as for c2c, the
    policy sampled (not its argmax) with torch seeded ``i`` for episode ``i``
    (a deterministic policy on a deterministic emulator would play one episode
    ten times). Hyperparameters are RL Zoo's Atari PPO settings (8 envs of 128
    steps, 4 epochs, batch 256, learning rate 2.5e-4 and clip 0.1, both decayed
    linearly, entropy 0.01). Needs the ``ppo`` extra
    (``pip install 'c2c[ppo]'``: torch 2.13.0 and stable-baselines3). The training
    saves a checkpoint every :data:`CHECKPOINT_EVERY` env steps (under
    ``$C2C_CHECKPOINTS`` or ``~/.cache/c2c/ppo``); run again, a stopped training
    continues from it, and the stored result lists where it resumed (``resumed_at``).

Both train and play on the game exactly as c2c's controllers do: the same
actions, end rule (the first life lost for the life games), cap and reset seed.
"""
from __future__ import annotations

import json
import os
import shutil
import statistics
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from c2c import paths
from c2c.errors import C2CError
from c2c.latency import ppo_missing
from c2c.llm.store import atomic_write_json

BASELINES = paths.fixtures() / "baselines"
FORMAT = "c2c-baselines-1"
SEEDS = tuple(range(10))
PPO_STEPS = 100_000
FRAME = 84                       # frames are FRAME x FRAME grayscale
STACK = 4
CHECKPOINT_EVERY = 10 * 8 * 128  # env steps between PPO checkpoints: ten rollouts of the 8 envs
PPO_SETTINGS = {"n_envs": 8, "n_steps": 128, "n_epochs": 4, "batch_size": 256, "learning_rate": 2.5e-4,
                "clip_range": 0.1, "ent_coef": 0.01, "vf_coef": 0.5, "schedule": "linear"}


class BaselineError(C2CError):
    """A baseline could not be measured; the message says why and what to do."""


def make_game(game: str, render: bool = False):
    from c2c.envs import make
    return make(game, render_mode="rgb_array") if render else make(game)


def play(env, choose: Callable[[Any], Any]) -> dict:
    """One episode of ``env`` under ``choose(observation) -> action``; its score and ticks."""
    obs, info = env.reset()
    score, ticks = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(choose(obs))
        score += float(reward)
        ticks += 1
        if terminated or truncated:
            break
    return {"score": _number(info.get("score", score)), "ticks": ticks}


def _number(x: float) -> float | int:
    return int(x) if float(x).is_integer() else float(x)


def summary(episodes: Sequence[dict], seeds: Sequence[int], *, env_steps: int, **extra: Any) -> dict:
    scores = [e["score"] for e in episodes]
    return {"score": _number(statistics.median(scores)), "scores": scores, "seeds": list(seeds),
            "ticks": [e["ticks"] for e in episodes], "env_steps": env_steps,
            "eval_env_steps": sum(e["ticks"] for e in episodes), **extra}


def random_baseline(game: str, seeds: Sequence[int] = SEEDS) -> dict:
    """The uniform random policy's median score over ``seeds`` (``env_steps`` 0: nothing is trained)."""
    env = make_game(game)
    names = tuple(env.action_space.names)
    t0 = time.perf_counter()
    episodes = []
    for seed in seeds:
        rng = np.random.default_rng(seed)
        episodes.append(play(env, lambda _obs: names[int(rng.integers(len(names)))]))
    env.close()
    return summary(episodes, seeds, env_steps=0, actions=list(names), eval_s=round(time.perf_counter() - t0, 1))


# ----------------------------------------------------------------------------- PPO on frames


def gray(frame: np.ndarray, size: int = FRAME) -> np.ndarray:
    """An RGB screen as a ``size`` x ``size`` uint8 luminance image (ITU-R 601 weights, bilinear)."""
    from PIL import Image
    luminance = frame[..., 0] * 0.299 + frame[..., 1] * 0.587 + frame[..., 2] * 0.114
    image = Image.fromarray(luminance.astype(np.uint8))
    return np.asarray(image.resize((size, size), Image.BILINEAR), dtype=np.uint8)


def frame_env(game: str):
    """The c2c game as a gymnasium env of 1x84x84 frames and integer actions (same rules, cap, seed)."""
    import gymnasium as gym

    class Frames(gym.Wrapper):
        def __init__(self, env):
            super().__init__(env)
            self.names = tuple(env.action_space.names)
            self.action_space = gym.spaces.Discrete(len(self.names))
            self.observation_space = gym.spaces.Box(0, 255, (1, FRAME, FRAME), np.uint8)

        def _frame(self) -> np.ndarray:
            return gray(self.env.render())[None]

        def reset(self, **kw):
            _, info = self.env.reset(**kw)
            return self._frame(), info

        def step(self, action):
            _, reward, terminated, truncated, info = self.env.step(self.names[int(action)])
            return self._frame(), float(reward), terminated, truncated, info

    return Frames(make_game(game, render=True))


def _linear(start: float) -> Callable[[float], float]:
    return lambda progress_remaining: progress_remaining * start


def checkpoint_dir(game: str, steps: int, seed: int) -> Path:
    """Where an unfinished PPO training of ``game`` keeps its checkpoint (``$C2C_CHECKPOINTS`` or the cache)."""
    base = os.environ.get("C2C_CHECKPOINTS")
    return (Path(base) if base else paths.cache() / "ppo") / f"{game}-{steps}-seed{seed}"


def _checkpointer(folder: Path, every: int, spent_before: float, started: float, resumed_at: list[int]):
    """An SB3 callback that saves the model and its training state every ``every`` env steps (atomically)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Checkpoint(BaseCallback):
        def __init__(self):
            super().__init__()
            self.saved = self.num_timesteps

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            if self.num_timesteps - self.saved < every:
                return
            folder.mkdir(parents=True, exist_ok=True)
            self.model.save(folder / "model.tmp.zip")
            os.replace(folder / "model.tmp.zip", folder / "model.zip")
            atomic_write_json(folder / "state.json", {
                "num_timesteps": int(self.num_timesteps), "resumed_at": resumed_at,
                "train_s": round(spent_before + time.perf_counter() - started, 1)})
            self.saved = self.num_timesteps

    return Checkpoint()


def train_ppo(game: str, steps: int = PPO_STEPS, seed: int = 0, log: Callable[[str], None] = print,
              checkpoint_every: int = CHECKPOINT_EVERY):
    """A PPO CnnPolicy trained ``steps`` env steps on the game's frames; (model, seconds, resumed_at).

    Every ``checkpoint_every`` env steps the model is saved under :func:`checkpoint_dir`;
    a training that was stopped continues from its last checkpoint (``resumed_at``
    lists the env steps it resumed from; ``seconds`` sums every session's training
    time), and the checkpoint is removed once the training is done.
    """
    why = ppo_missing()
    if why:
        raise BaselineError(why)
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecFrameStack

    s = PPO_SETTINGS
    vec = VecFrameStack(DummyVecEnv([lambda: frame_env(game) for _ in range(s["n_envs"])]), STACK,
                        channels_order="first")
    vec.seed(seed)
    folder = checkpoint_dir(game, steps, seed)
    state_file = folder / "state.json"
    spent_before, resumed_at = 0.0, []
    if state_file.is_file() and (folder / "model.zip").is_file():
        state = json.loads(state_file.read_text(encoding="utf-8"))
        model = PPO.load(folder / "model.zip", env=vec, device="cpu")
        spent_before, resumed_at = float(state["train_s"]), [*state["resumed_at"], int(model.num_timesteps)]
        log(f"{game}: PPO continues from its checkpoint at {model.num_timesteps:,} env steps ({folder})")
    else:
        model = PPO("CnnPolicy", vec, n_steps=s["n_steps"], n_epochs=s["n_epochs"], batch_size=s["batch_size"],
                    learning_rate=_linear(s["learning_rate"]), clip_range=_linear(s["clip_range"]),
                    ent_coef=s["ent_coef"], vf_coef=s["vf_coef"], seed=seed, device="cpu", verbose=0)
    t0 = time.perf_counter()
    model.learn(total_timesteps=max(steps - model.num_timesteps, 0), reset_num_timesteps=not resumed_at,
                callback=_checkpointer(folder, checkpoint_every, spent_before, t0, resumed_at))
    seconds = spent_before + time.perf_counter() - t0
    log(f"{game}: PPO trained {model.num_timesteps:,} env steps in {seconds:.0f} s")
    vec.close()
    shutil.rmtree(folder, ignore_errors=True)
    return model, seconds, resumed_at


def evaluate_ppo(model, game: str, seeds: Sequence[int] = SEEDS) -> list[dict]:
    """Episodes of the trained policy, sampled with torch seeded by each seed, on the env as for c2c."""
    import torch
    env = frame_env(game)
    episodes = []
    for seed in seeds:
        torch.manual_seed(seed)
        stack = np.zeros((STACK, FRAME, FRAME), np.uint8)      # as VecFrameStack: zeros, newest frame last

        def choose(frame):
            stack[:-1] = stack[1:]
            stack[-1] = frame[0]
            action, _ = model.predict(stack[None], deterministic=False)
            return int(action[0])

        episodes.append(play(env, choose))
    env.close()
    return episodes


def ppo_baseline(game: str, steps: int = PPO_STEPS, seeds: Sequence[int] = SEEDS, seed: int = 0,
                 log: Callable[[str], None] = print) -> dict:
    model, seconds, resumed_at = train_ppo(game, steps, seed, log)
    t0 = time.perf_counter()
    episodes = evaluate_ppo(model, game, seeds)
    import stable_baselines3
    import torch
    return summary(episodes, seeds, env_steps=int(model.num_timesteps), train_s=round(seconds, 1),
                   eval_s=round(time.perf_counter() - t0, 1), training_seed=seed, policy="CnnPolicy",
                   frames=[STACK, FRAME, FRAME], settings=PPO_SETTINGS, device="cpu",
                   versions={"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__},
                   **({"resumed_at": resumed_at} if resumed_at else {}))


# ----------------------------------------------------------------------------- storage


def path_for(game: str, root: Path = BASELINES) -> Path:
    return Path(root) / f"{game}.json"


def load(game: str, root: Path = BASELINES) -> dict:
    """The stored baselines of ``game`` (``{}`` when none are stored)."""
    path = path_for(game, root)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}
    except json.JSONDecodeError as e:
        raise BaselineError(f"{path} is not valid JSON ({e}); measure it again with c2c baseline") from None
    if data.get("format") != FORMAT:
        raise BaselineError(f"{path} is not a c2c baselines file (format {data.get('format')!r}, expected {FORMAT})")
    return data.get("baselines", {})


def store(game: str, name: str, result: dict, command: str, root: Path = BASELINES) -> Path:
    """Keep ``result`` as the ``name`` baseline of ``game`` (the others in the file stay)."""
    path = path_for(game, root)
    kept = load(game, root)
    kept[name] = {**result, "command": command}
    atomic_write_json(path, {"format": FORMAT, "game": game, "baselines": dict(sorted(kept.items()))},
                      allow_nan=False)
    return path
