"""Containment costs nothing per decision: a loaded policy against the same function as plain Python.

    python benchmarks/containment.py [--quick]

Prints the median decision time of a Pong-style policy (i) defined as plain
Python with the real builtins and (ii) checked and loaded by c2c.program, on
the same states, in the same run (inside one contained child, where programs
run), and their ratio (target: at most 1.2x). It also prints what an isolated
child costs (namespace, dropped uid, limits, scratch folder) beside a bare
fork measured in the same run (target: under 50 ms), and one whole episode.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from c2c import latency, program, sandbox  # noqa: E402
from c2c.rollout import play_contained  # noqa: E402
from c2c.schema import objects  # noqa: E402

POLICY = '''\
import math

LEAD = 5
DEADZONE = 4.0

def policy(state):
    objs = objects(state)
    me = objs.get("player")
    ball = objs.get("ball")
    if me is None or ball is None:
        return "noop"
    target = ball.y + ball.dy * LEAD
    if me.y < target - DEADZONE:
        return "down"
    if me.y > target + DEADZONE:
        return "up"
    return "noop"
'''


def states(n: int) -> list[dict]:
    out = []
    for i in range(n):
        out.append({"player": [[140.0, 40.0 + i % 120]], "player_size": [[4, 15]], "player_velocity": [[0, (i % 5) - 2]],
                    "enemy": [[16.0, 100.0]], "enemy_size": [[4, 15]], "enemy_velocity": [[0, 1]],
                    "ball": [[20.0 + i % 100, 60.0 + (i * 7) % 90]], "ball_size": [[2, 4]],
                    "ball_velocity": [[2, (i % 7) - 3]], "score": [0], "won": False, "lost": False})
    return out


def plain_policy():
    ns = {"objects": objects}
    exec(compile(POLICY, "plain.py", "exec"), ns)   # trusted: our own source, real builtins
    return ns["policy"]


def median_ns(fn, sample: list[dict], repeats: int) -> float:
    """Median over states of the median of ``repeats`` timed calls (the latency protocol's timing)."""
    return statistics.median(latency.time_per_state(fn, sample, repeats))


def _decision_times(n: int, repeats: int, rounds: int) -> dict:
    """Runs in a contained child (the only place a program may be loaded): both policies, alternating."""
    sample = states(n)
    plain, loaded = plain_policy(), program.load(POLICY).fn
    assert [plain(s) for s in sample] == [loaded(s) for s in sample]
    a, b = [], []
    for _ in range(rounds):                    # alternate to share the machine's noise
        a.append(median_ns(plain, sample, repeats))
        b.append(median_ns(loaded, sample, repeats))
    return {"plain": statistics.median(a), "loaded": statistics.median(b)}


def _bare_fork(fn) -> float:
    """Today's floor: fork, call, JSON back through a pipe, wait; no isolation layer."""
    import json
    import os
    t0 = time.perf_counter()
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        os.write(w, json.dumps(fn()).encode())
        os._exit(0)
    os.close(w)
    with os.fdopen(r, "rb") as f:
        json.loads(f.read())
    os.waitpid(pid, 0)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    n, repeats, rounds = (300, 5, 3) if args.quick else (300, 25, 7)
    out = sandbox.run(_decision_times, n, repeats, rounds, limits=sandbox.Limits(time_s=600))
    assert out.ok, out.error
    pa, pb = out.value["plain"], out.value["loaded"]
    print(f"decision time, median of {n} states x {repeats} calls, {rounds} alternating rounds, "
          "both timed inside one contained child")
    print(f"  plain Python policy     {pa / 1000:8.3f} us")
    print(f"  c2c-loaded policy       {pb / 1000:8.3f} us")
    print(f"  ratio loaded/plain      {pb / pa:8.3f}   (target <= 1.2)")

    from conftest import TinyEnv
    import numpy  # noqa: F401  (a realistic host: numpy loaded, as in every c2c run)
    calls = 20 if args.quick else 100
    bare = statistics.median(_bare_fork(lambda: 1) for _ in range(calls))
    isolated = statistics.median(sandbox.run(len, [1]).elapsed_s for _ in range(calls))
    print(f"per child, median of {calls}: bare fork + JSON {bare * 1000:.2f} ms, isolated child "
          f"(namespace, uid, limits, scratch) {isolated * 1000:.2f} ms, ratio {isolated / bare:.2f} "
          "(target: isolated < 50 ms)")
    episodes = 5 if args.quick else 20
    t0 = time.perf_counter()
    for i in range(episodes):
        play_contained(POLICY, lambda: TinyEnv(200), seed=i, fallback="noop", limits=sandbox.Limits(time_s=30))
    contained = (time.perf_counter() - t0) / episodes
    print(f"episode of 200 ticks in its isolated child: {contained * 1000:.2f} ms (load, play, record, JSON)")


if __name__ == "__main__":
    main()
