"""Overhead of c2c's Atari state dicts over the raw OCAtari step loop.

For each game, the baseline ("raw") steps the very OCAtari object that the c2c env
wraps, with the same ALE frame repetition, the same fixed action sequence and resets
at the same decisions, but builds no state dict and applies no episode rules; "c2c"
steps ``make(name)`` with the same actions. The two alternate, block after block, and
each keeps its fastest block. ticks = decisions. The target is ratio >= 0.90.

    /work/venv/bin/python benchmarks/envs_atari.py [--quick]
"""
from __future__ import annotations

import argparse
import time

import numpy as np

from c2c.envs import make
from c2c.envs import atari  # noqa: F401  (registers the Atari names)

GAMES = ("pong", "spaceinvaders", "asterix", "breakout", "fishingderby", "freeway")
QUICK_GAMES = ("pong", "spaceinvaders", "breakout")
ACTION_SEED = 0


def _c2c_block(env, actions: list[str]) -> tuple[float, list[int]]:
    """Seconds to step the c2c env through ``actions``; the decisions where it reset."""
    resets = []
    start = time.perf_counter()
    env.reset()
    for i, action in enumerate(actions):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
            resets.append(i)
    return time.perf_counter() - start, resets


def _raw_block(ocatari, indices: list[int], resets: list[int], seed: int) -> float:
    """Seconds to step the bare OCAtari env through ``indices``, resetting where c2c did."""
    reset_at = set(resets)
    start = time.perf_counter()
    ocatari.reset(seed=seed)
    for i, index in enumerate(indices):
        _, _, truncated, terminated, _ = ocatari.step(index)
        if i in reset_at or truncated or terminated:
            ocatari.reset(seed=seed)
    return time.perf_counter() - start


def bench(quick: bool) -> list[dict]:
    """One row per game: raw and c2c decisions per second and their ratio."""
    decisions, rounds = (200, 2) if quick else (1_500, 3)
    rows = []
    for name in QUICK_GAMES if quick else GAMES:
        env = make(name)
        names = env.action_space.names
        rng = np.random.default_rng(ACTION_SEED)
        actions = [names[i] for i in rng.integers(len(names), size=decisions)]
        indices = [env.ale_action(a) for a in actions]
        best_raw = best_c2c = float("inf")
        for _ in range(rounds):
            seconds, resets = _c2c_block(env, actions)
            best_c2c = min(best_c2c, seconds)
            best_raw = min(best_raw, _raw_block(env.ocatari, indices, resets, env.reset_seed))
        env.close()
        raw, c2c = decisions / best_raw, decisions / best_c2c
        rows.append({"family": "atari", "env": name, "raw_ticks_per_s": round(raw, 1),
                     "c2c_ticks_per_s": round(c2c, 1), "ratio": round(c2c / raw, 3)})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer games and decisions")
    rows = bench(parser.parse_args().quick)
    print(f"{'env':<14} {'raw ticks/s':>12} {'c2c ticks/s':>12} {'ratio':>6} {'overhead':>9}")
    for row in rows:
        print(f"{row['env']:<14} {row['raw_ticks_per_s']:>12.1f} {row['c2c_ticks_per_s']:>12.1f} "
              f"{row['ratio']:>6.3f} {1 - row['ratio']:>8.1%}")


if __name__ == "__main__":
    main()
