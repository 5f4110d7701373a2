"""Refit throughput: search env steps per second, serial against a pool on all cores.

The same coordinate search (the recorded Flappy champion on ``narrow``, then on
``inverted``) runs once serially and once on a process pool with every core, in
the same run; both must give the same refit. Printed: env steps, seconds, env
steps per second, and the ratio pool / serial.

    /work/venv/bin/python benchmarks/refit.py [--quick] [--workers N]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from c2c import refit
from c2c.parallel import SerialExecutor, default_workers, make_executor
from c2c.transfer import load_program

RUN = Path(__file__).resolve().parents[1] / "fixtures/runs/flappy/run.json"
CELLS = ("narrow", "inverted")
FULL = {"cap": 20_000, "budget": None}          # two full passes
QUICK = {"cap": 3_000, "budget": 40_000}


def measure(source: str, executor, cap: int, budget: int | None) -> tuple[list, int, float]:
    start = time.perf_counter()
    results = [refit.coordinate(source, v, executor=executor, cap=cap, budget=budget) for v in CELLS]
    return results, sum(r.env_steps for r in results), time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"cap {QUICK['cap']}, {QUICK['budget']:,} steps per cell")
    ap.add_argument("--workers", type=int, default=None, help="pool size (default all cores)")
    args = ap.parse_args()
    settings = QUICK if args.quick else FULL
    source = load_program(RUN)
    workers = args.workers or default_workers()

    serial, steps_s, secs_s = measure(source, SerialExecutor(), **settings)
    with make_executor("process", workers) as pool:
        measure(source, pool, **settings)                 # warm the workers' env caches
        pooled, steps_p, secs_p = measure(source, pool, **settings)
    same = [a.to_dict() for a in serial] == [b.to_dict() for b in pooled]

    print(f"coordinate refit of {', '.join(CELLS)}: cap {settings['cap']:,}, "
          f"budget {settings['budget'] or 'two full passes'}")
    print(f"{'executor':<18} {'env steps':>10} {'seconds':>8} {'steps/s':>10}")
    print(f"{'serial':<18} {steps_s:>10,} {secs_s:>8.2f} {steps_s / secs_s:>10,.0f}")
    print(f"{f'process x{workers}':<18} {steps_p:>10,} {secs_p:>8.2f} {steps_p / secs_p:>10,.0f}")
    print(f"ratio pool/serial: {(steps_p / secs_p) / (steps_s / secs_s):.2f}x on {workers} workers; "
          f"same refits: {same}")


if __name__ == "__main__":
    main()
