"""The PPO rows: Stable-Baselines3 policies with untrained weights, timed on the CPU, one thread.

``CnnPolicy.predict`` on 4x84x84 uint8 Atari frame stacks and
``MlpPolicy.predict`` on MuJoCo states (the forward pass costs the same
untrained). Needs the ``ppo`` extra; without it the rows are skipped, saying why.
"""
from __future__ import annotations

from typing import Sequence

from c2c.latency.timing import DEFAULT_REPEATS, DEFAULT_STATES, measure, skipped

ATARI_FRAMES = (4, 84, 84)            # the Atari preprocessing stack PPO sees
ATARI_ACTIONS = 6                     # Pong's full ALE action set
FRAME_SEED = 0

CNN = "PPO CnnPolicy predict (4x84x84 frames, untrained)"
MLP = "PPO MlpPolicy predict (MuJoCo observation, untrained)"


def ppo_missing() -> str | None:
    """None if torch and stable-baselines3 import, else why not (one sentence)."""
    try:
        import stable_baselines3  # noqa: F401
        import torch  # noqa: F401
    except ImportError as e:
        return (f"torch / stable-baselines3 are not importable ({e}); "
                "install the ppo extra with: pip install -e '.[ppo]' (or pip install 'c2c[ppo]')")
    return None


def atari_frames(n: int, seed: int = FRAME_SEED) -> list:
    """``n`` deterministic 4x84x84 uint8 frame stacks (the network's cost does not depend on the pixels)."""
    import numpy as np
    rng = np.random.default_rng(seed)
    return [rng.integers(0, 256, ATARI_FRAMES, dtype=np.uint8) for _ in range(n)]


def ppo_rows(states: int = DEFAULT_STATES, repeats: int = DEFAULT_REPEATS,
             mujoco_states: Sequence[dict] | None = None) -> list[dict]:
    """PPO CnnPolicy and MlpPolicy rows, or skipped rows saying why."""
    why = ppo_missing()
    if why:
        return [skipped(CNN, "ppo", f"PPO skipped: {why}"), skipped(MLP, "ppo", f"PPO skipped: {why}")]
    import numpy as np
    import torch
    from gymnasium import spaces
    from stable_baselines3 import PPO
    torch.set_num_threads(1)
    note = "untrained weights; CPU, torch.set_num_threads(1)"
    constant_lr = lambda _: 3e-4  # noqa: E731 (required by the constructor, unused for inference)
    cnn = PPO.policy_aliases["CnnPolicy"](spaces.Box(0, 255, ATARI_FRAMES, np.uint8),
                                          spaces.Discrete(ATARI_ACTIONS), constant_lr)
    cnn.set_training_mode(False)
    rows = [measure(CNN, lambda obs: cnn.predict(obs, deterministic=True), atari_frames(states), repeats,
                    kind="ppo", note=note + "; deterministic random frames")]
    if mujoco_states:
        from c2c.envs.mujoco import to_vector
        obs = [to_vector(s).astype(np.float32) for s in mujoco_states]
        where = "the continuous champion's states"
    else:
        obs = list(np.random.default_rng(FRAME_SEED).standard_normal((states, 17)).astype(np.float32))
        where = "17 standard-normal values (no stored continuous champion)"
    mlp = PPO.policy_aliases["MlpPolicy"](spaces.Box(-np.inf, np.inf, obs[0].shape, np.float32),
                                          spaces.Box(-1.0, 1.0, (6,), np.float32), constant_lr)
    mlp.set_training_mode(False)
    rows.append(measure(MLP, lambda o: mlp.predict(o, deterministic=True), obs, repeats, kind="ppo",
                        note=f"{note}; {len(obs[0])} inputs: {where}"))
    return rows
