"""Flappy Bird throughput: the full env step (with its state dict) against the raw physics.

For each environment (the base game and the eight dynamics changes) an action sequence
is recorded once with a small state-dict controller, then replayed twice on the same
env in the same run:

- raw: ``FlappyBird._advance(flap)``, the env's own physics tick (schedule, bird,
  pipes, spawning, scoring, collisions) without the ``step`` API and without building
  the observation dict;
- c2c: ``FlappyBird.step(action)``, which validates the action name, advances the same
  physics and builds the observation dict and info.

Both replays take the same ticks, so the ratio c2c / raw is the cost of the state dict
and the Gymnasium API. Controller time is excluded from both. Best of ``REPEATS``.

    /work/venv/bin/python benchmarks/envs_flappy.py [--quick]
"""
from __future__ import annotations

import argparse
import time

from c2c.envs.flappy import VARIANTS, FlappyBird

TICKS = 20_000           # ticks replayed per environment (the evaluation cap)
QUICK_TICKS = 3_000
REPEATS = 3
QUICK_REPEATS = 1
TARGET = 50_000          # ticks/s the full step must reach


def _controller(state: dict) -> str:
    """Flap when the bird's next bottom edge comes within 22 px of the next gap's floor."""
    y, dy = state["bird"][0][1], state["bird_velocity"][0][1]
    for (cx, _), (w, h) in zip(state["pipe"][1::2], state["pipe_size"][1::2]):
        if cx + w / 2 > 97:                        # not yet past the bird's left edge
            return "flap" if y + 13 + dy > 536 - h - 22 else "noop"
    return "noop"


def _record(env: FlappyBird, ticks: int) -> list[list[str]]:
    """Episodes of controller actions, ``ticks`` in all (episodes end by death or the cap)."""
    episodes, total = [], 0
    while total < ticks:
        state, _ = env.reset()
        actions = []
        done = False
        while not done and total < ticks:
            a = _controller(state)
            actions.append(a)
            state, _, terminated, truncated, _ = env.step(a)
            done = terminated or truncated
            total += 1
        episodes.append(actions)
    return episodes


def _time_raw(env: FlappyBird, episodes: list[list[str]]) -> float:
    flags = [[a == "flap" for a in actions] for actions in episodes]
    start = time.perf_counter()
    for episode in flags:
        env.reset()
        advance = env._advance
        for flap in episode:
            advance(flap)
    return time.perf_counter() - start


def _time_step(env: FlappyBird, episodes: list[list[str]]) -> float:
    start = time.perf_counter()
    for episode in episodes:
        env.reset()
        step = env.step
        for action in episode:
            step(action)
    return time.perf_counter() - start


def bench(quick: bool) -> list[dict]:
    """One row per environment: raw and full-step ticks per second, and their ratio."""
    ticks = QUICK_TICKS if quick else TICKS
    repeats = QUICK_REPEATS if quick else REPEATS
    rows = []
    for variant in (None, *VARIANTS):
        env = FlappyBird(variant=variant)
        episodes = _record(env, ticks)
        raw = min(_time_raw(env, episodes) for _ in range(repeats))
        full = min(_time_step(env, episodes) for _ in range(repeats))
        raw_rate, full_rate = ticks / raw, ticks / full
        rows.append({
            "family": "flappy",
            "env": "flappy" if variant is None else f"flappy[{variant}]",
            "episodes": len(episodes),
            "raw_ticks_per_s": round(raw_rate),
            "c2c_ticks_per_s": round(full_rate),
            "ratio": round(full_rate / raw_rate, 3),
        })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_TICKS} ticks per env, one repeat")
    args = parser.parse_args()
    rows = bench(args.quick)
    print(f"{'env':<20} {'episodes':>8} {'raw ticks/s':>12} {'c2c ticks/s':>12} {'ratio':>6}")
    for r in rows:
        print(f"{r['env']:<20} {r['episodes']:>8} {r['raw_ticks_per_s']:>12,} "
              f"{r['c2c_ticks_per_s']:>12,} {r['ratio']:>6.3f}")
    slowest = min(r["c2c_ticks_per_s"] for r in rows)
    verdict = "ok" if slowest >= TARGET else "BELOW TARGET"
    print(f"slowest full step: {slowest:,} ticks/s (target {TARGET:,}: {verdict})")


if __name__ == "__main__":
    main()
