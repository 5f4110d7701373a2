"""c2c's own part of a feature-map decision, beside a bare matrix product measured in the same run.

A feature-map decision is ``clip(W @ normalize(phi(o, t)))``: the LLM's ``phi`` (timed by
``c2c latency``), then what c2c adds, which this benchmark times on each stored feature-map
champion's own ``W`` and frozen normalizer (no LLM code runs here):

  (i)  check: the map's output (a list of floats) made a float vector and checked
       (``continuous.checks._as_terms``: length, shape, finite);
  (ii) act: ``LinearPolicy.act``, ``clip(W @ ((x - shift) / scale), low, high)``;
and the baseline, a bare ``W @ x``. Inputs: 300 vectors drawn around the normalizer's
mean (seed 0). CPU time per call, median over blocks; prints microseconds and (i)+(ii)
over the baseline.

    /work/venv/bin/python benchmarks/linear_policy.py [--quick]
"""
from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time

import numpy as np

from c2c import ars, champions
from c2c.continuous import load_champion, make_env
from c2c.continuous.checks import _as_terms
from c2c.continuous.fitting import LinearPolicy

VECTORS = 300
BLOCKS, QUICK_BLOCKS = 15, 3
ROUNDS, QUICK_ROUNDS = 10, 1


def per_call_us(f, inputs: list, rounds: int, blocks: int) -> float:
    samples = []
    for _ in range(blocks):
        start = time.thread_time_ns()
        for _ in range(rounds):
            for x in inputs:
                f(x)
        samples.append((time.thread_time_ns() - start) / (rounds * len(inputs)) / 1000)
    return statistics.median(samples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few, short blocks")
    args = parser.parse_args()
    rounds, blocks = (QUICK_ROUNDS, QUICK_BLOCKS) if args.quick else (ROUNDS, BLOCKS)
    print(f"{platform.python_implementation()} {platform.python_version()} ({sys.executable}); "
          f"{VECTORS} vectors x {rounds} rounds per block, median of {blocks} blocks, CPU microseconds per call")
    print(f"  {'task':<24}{'W':>8}{'(i) check':>11}{'(ii) act':>10}{'W @ x':>9}{'(i)+(ii) / W @ x':>18}")
    for path in champions.continuous_champions():
        data = load_champion(path)
        if data["source"] is None:
            continue                                 # raw-observation baselines have no map to check
        policy = LinearPolicy.of_champion(data, None, make_env(data["task"], data.get("env_options") or {}))
        m = policy.m
        normalizer = ars.Normalizer.from_dict(data["normalizer"]).frozen()
        rng = np.random.default_rng(0)
        vectors = [normalizer.shift + normalizer.scale * rng.standard_normal(m) for _ in range(VECTORS)]
        lists = [[float(v) for v in x] for x in vectors]
        assert all(np.array_equal(_as_terms(a, m), x) for a, x in zip(lists, vectors))
        W = policy.W
        check = per_call_us(lambda a: _as_terms(a, m), lists, rounds, blocks)
        act = per_call_us(policy.act, vectors, rounds, blocks)
        bare = per_call_us(W.__matmul__, vectors, rounds, blocks)
        shape = f"{W.shape[0]}x{W.shape[1]}"
        print(f"  {data['task']:<24}{shape:>8}{check:>8.2f} us{act:>7.2f} us{bare:>6.2f} us{(check + act) / bare:>17.1f}x")


if __name__ == "__main__":
    main()
