"""Ticks per second of c2c's named-dict MuJoCo envs against the raw v5 envs.

Each pair (``gymnasium.make("<Task>-v5")`` and ``c2c.envs.make("<task>")``) is
stepped with the same seeded uniform-random action sequence, in alternating
blocks within one run so that machine noise hits both alike; an episode that
ends is reset (the reset is timed too). ``ratio`` = c2c / raw, so
``1 - ratio`` is the cost of the named dict.

    /work/venv/bin/python benchmarks/envs_mujoco.py [--quick]
"""
from __future__ import annotations

import argparse
import gc
import time

import gymnasium as gym
import numpy as np

from c2c.envs import make
from c2c.envs.mujoco import TASKS

ENVS = ("halfcheetah", "hopper", "walker2d", "ant", "humanoid")
SEED = 0
BLOCK_STEPS = 500
BLOCKS = {True: 2, False: 10}      # alternating blocks per env: quick / full


def _run_block(env: gym.Env, actions: np.ndarray, seed: int) -> float:
    """Seconds to take every action of ``actions``, resetting whenever an episode ends."""
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(seed=seed)
    return time.perf_counter() - start


def bench(quick: bool) -> list[dict]:
    """One row per env: raw and c2c ticks per second and their ratio."""
    rows = []
    for name in ENVS:
        raw = gym.make(TASKS[name].v5_id)
        named = make(name)
        low, high = raw.action_space.low, raw.action_space.high
        rng = np.random.default_rng(SEED)
        raw.reset(seed=SEED)
        named.reset(seed=SEED)
        raw_seconds = named_seconds = 0.0
        steps = 0
        gc.collect()
        for _ in range(BLOCKS[quick]):
            actions = rng.uniform(low, high, size=(BLOCK_STEPS, low.size)).astype(low.dtype)
            raw_seconds += _run_block(raw, actions, SEED)
            named_seconds += _run_block(named, actions, SEED)
            steps += BLOCK_STEPS
        raw.close()
        named.close()
        raw_rate, named_rate = steps / raw_seconds, steps / named_seconds
        rows.append({"family": "mujoco", "env": name,
                     "raw_ticks_per_s": round(raw_rate, 1), "c2c_ticks_per_s": round(named_rate, 1),
                     "ratio": round(named_rate / raw_rate, 3)})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few seconds instead of a minute")
    args = parser.parse_args()
    print(f"{'env':<14}{'raw ticks/s':>14}{'c2c ticks/s':>14}{'ratio':>8}")
    for row in bench(args.quick):
        print(f"{row['env']:<14}{row['raw_ticks_per_s']:>14.0f}{row['c2c_ticks_per_s']:>14.0f}"
              f"{row['ratio']:>8.3f}")


if __name__ == "__main__":
    main()
