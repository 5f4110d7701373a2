"""ARS rollout throughput: serial against the process pool, and the cost of map + policy.

    python benchmarks/ars.py [--quick] [--task halfcheetah] [--workers N]

Everything is measured in this run on this machine, and reported as env steps
per second and as ratios against a baseline measured alongside:

* raw env: HalfCheetah stepped with a fixed action, nothing else (the floor);
* map + policy, serial: ARS rollouts of the example feature map
  (fixtures/example_feature_map.py, written by a person) through
  ``c2c.continuous.play``, in this process;
* map + policy, pool: the same ARS iterations through a process pool of N
  workers (default: every core). The fitted W is checked identical.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from c2c import ars, continuous, parallel

EXAMPLE_MAP = Path(__file__).resolve().parents[1] / "fixtures" / "example_feature_map.py"


def raw_env_rate(task: str, steps: int) -> float:
    env = continuous.make_env(task)
    action = np.zeros(env.action_space.shape)
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset(seed=0)
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def fit_rate(task: str, source: str, config: ars.ARSConfig, executor) -> tuple[float, ars.Fit]:
    # one untimed rollout per worker first, so that env construction is not measured
    continuous.Player(task, source, continuous.TERMS, executor)(
        [ars.Rollout(np.zeros((6, continuous.TERMS)), ars.Normalizer(continuous.TERMS).frozen(), 0, False)]
        * executor.workers)
    start = time.perf_counter()
    fit = continuous.fit_map(task, source, config, executor, progress=False)
    return fit.env_steps / (time.perf_counter() - start), fit


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="3 ARS iterations instead of 10")
    p.add_argument("--task", default="halfcheetah")
    p.add_argument("--workers", type=int, default=None, help="pool workers (default: every core)")
    args = p.parse_args()
    source = EXAMPLE_MAP.read_text(encoding="utf-8")
    iterations = 3 if args.quick else 10
    config = ars.ARSConfig(iterations=iterations, probe_every=iterations)
    raw = raw_env_rate(args.task, 5000 if args.quick else 20000)
    serial, fit_serial = fit_rate(args.task, source, config, parallel.SerialExecutor())
    with parallel.make_executor("process", args.workers or parallel.default_workers()) as pool:
        pooled, fit_pool = fit_rate(args.task, source, config, pool)
        workers = pool.workers
    same = np.array_equal(fit_serial.W, fit_pool.W)
    print(f"{args.task}: {iterations} ARS iterations x 16 rollouts, {fit_serial.env_steps:,} env steps per fit")
    print(f"{'what':<34} {'env steps/s':>12} {'ratio':>8}")
    print(f"{'raw env, serial':<34} {raw:>12,.0f} {1.0:>8.2f}")
    print(f"{'map + policy, serial':<34} {serial:>12,.0f} {serial / raw:>8.2f}")
    print(f"{f'map + policy, pool of {workers}':<34} {pooled:>12,.0f} {pooled / raw:>8.2f}")
    print(f"pool speed-up over serial: {pooled / serial:.2f}x on {workers} workers (target >= 1.7x on 2 cores)")
    print(f"map + policy overhead over raw stepping: {100 * (raw / serial - 1):.0f}% more time per step")
    print(f"fitted W identical serial vs pool: {same}")
    est = 1449 * 1000 / pooled
    print(f"estimated full {args.task} fit (1,440 episodes + probes, 1000-step episodes): {est:.0f} s on the pool")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
