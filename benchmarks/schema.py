"""Cost of the object API against a dict-only controller, on a Pong-like state.

Times, per call (CPU time of this thread over blocks of many calls, median over
blocks; CPU time rather than wall time so that other jobs on a shared machine do
not count):
  (a) a dict-only Pong decision: read the ball's and the player's y from the lists;
  (b) the same decision through ``objects(state)`` and two ``get()`` calls;
  (c) building ``objects(state)`` and the two ``get()`` calls alone;
  (d) on a Breakout-like state of 60 blocks: the lowest block, from the raw lists;
  (e) the same through ``objects(state).all("block")``;
and an empty call for the loop and call overhead. Prints microseconds per call,
(b)/(a), and what the object API adds: (b) - (a) per decision (target: at most
1.5 us on CI's CPython), (e) - (d) per block. The interpreter matters (a PGO build
is faster), so the first line names it.

    /work/venv/bin/python benchmarks/schema.py [--quick]
"""
from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time

from c2c.schema import objects

CALLS_PER_BLOCK = 20_000
BLOCKS = 15
QUICK_CALLS_PER_BLOCK = 2_000
QUICK_BLOCKS = 5

PONG_STATE = {
    "player": [[140.0, 100.0]], "player_size": [[4, 16]], "player_velocity": [[0, 2]],
    "enemy": [[16.0, 90.0]], "enemy_size": [[4, 16]], "enemy_velocity": [[0, -1]],
    "ball": [[80.0, 120.5]], "ball_size": [[2, 4]], "ball_velocity": [[2, -1]],
    "score": [3], "won": False, "lost": False,
}


BLOCKS_STATE = {
    "player": [[80.0, 190.0]], "player_size": [[16, 4]], "player_velocity": [[1, 0]],
    "ball": [[60.0, 120.0]], "ball_size": [[2, 4]], "ball_velocity": [[1, 2]],
    "block": [[12.0 + 8 * (i % 15), 60.0 + 6 * (i // 15)] for i in range(60)],
    "block_size": [[8, 6]] * 60, "block_velocity": [[0, 0]] * 60,
    "score": [12], "won": False, "lost": False,
}
N_BLOCKS = len(BLOCKS_STATE["block"])


def empty_call(state: dict) -> str:
    """Call and loop overhead only."""
    return "noop"


def dict_decision(state: dict) -> str:
    """(a) Follow the ball with the paddle, reading the raw lists."""
    ball_y = state["ball"][0][1]
    player_y = state["player"][0][1]
    if ball_y < player_y:
        return "up"
    if ball_y > player_y:
        return "down"
    return "noop"


def objects_decision(state: dict) -> str:
    """(b) The same decision through the object API."""
    objs = objects(state)
    ball, player = objs.get("ball"), objs.get("player")
    if ball is None or player is None:
        return "noop"
    if ball.y < player.y:
        return "up"
    if ball.y > player.y:
        return "down"
    return "noop"


def build_and_get(state: dict) -> None:
    """(c) Only the object API's cost: the collection and two get() calls."""
    objs = objects(state)
    objs.get("ball")
    objs.get("player")


def dict_lowest_block(state: dict) -> float:
    """(d) The largest y among the blocks, from the raw lists."""
    lowest = -1.0
    for x, y in state["block"]:
        if y > lowest:
            lowest = y
    return lowest


def objects_lowest_block(state: dict) -> float:
    """(e) The same through the object API."""
    lowest = -1.0
    for block in objects(state).all("block"):
        if block.y > lowest:
            lowest = block.y
    return lowest


def time_per_call_ns(functions: list, state: dict, calls: int, blocks: int) -> dict:
    """Median CPU nanoseconds per call of each function; blocks of the functions are interleaved."""
    samples = {f.__name__: [] for f in functions}
    loop = range(calls)
    for _ in range(blocks):
        for f in functions:
            start = time.thread_time_ns()
            for _ in loop:
                f(state)
            samples[f.__name__].append((time.thread_time_ns() - start) / calls)
    return {name: statistics.median(values) for name, values in samples.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few, short blocks")
    args = parser.parse_args()
    calls = QUICK_CALLS_PER_BLOCK if args.quick else CALLS_PER_BLOCK
    blocks = QUICK_BLOCKS if args.quick else BLOCKS

    assert dict_decision(PONG_STATE) == objects_decision(PONG_STATE) == "down"
    assert dict_lowest_block(BLOCKS_STATE) == objects_lowest_block(BLOCKS_STATE) == 78.0
    functions = [empty_call, dict_decision, objects_decision, build_and_get]
    time_per_call_ns(functions, PONG_STATE, calls // 10 or 1, 1)  # warm up
    ns = time_per_call_ns(functions, PONG_STATE, calls, blocks)
    many = [dict_lowest_block, objects_lowest_block]
    ns.update(time_per_call_ns(many, BLOCKS_STATE, calls // 20 or 1, blocks))

    print(f"{platform.python_implementation()} {platform.python_version()} ({sys.executable}); "
          f"{blocks} blocks of {calls} calls, median of blocks, CPU microseconds per call")
    print(f"  empty call (overhead)                 {ns['empty_call'] / 1000:8.3f} us")
    print(f"  (a) dict-only decision                {ns['dict_decision'] / 1000:8.3f} us")
    print(f"  (b) decision through objects(state)   {ns['objects_decision'] / 1000:8.3f} us")
    print(f"  (c) objects(state) + two get() calls  {ns['build_and_get'] / 1000:8.3f} us")
    ratio = ns["objects_decision"] / ns["dict_decision"]
    print(f"  ratio (b)/(a)                         {ratio:8.2f}")
    added = (ns["objects_decision"] - ns["dict_decision"]) / 1000
    verdict = "met" if added <= 1.5 else "NOT met"
    print(f"  added by the object API, (b) - (a)    {added:8.3f} us   (target <= 1.5 us: {verdict})")
    print(f"  (d) lowest of {N_BLOCKS} blocks, raw lists      {ns['dict_lowest_block'] / 1000:8.3f} us")
    print(f"  (e) lowest of {N_BLOCKS} blocks, objects()      {ns['objects_lowest_block'] / 1000:8.3f} us")
    per_block = (ns["objects_lowest_block"] - ns["dict_lowest_block"]) / N_BLOCKS / 1000
    print(f"  added per block, ((e) - (d)) / {N_BLOCKS}      {per_block:8.3f} us")


if __name__ == "__main__":
    main()
