"""Everything together: every row measured in one run (``run``), the ratios, and the table printed.
"""
from __future__ import annotations

import platform
import sys
from pathlib import Path
from typing import Callable, Sequence

from c2c import paths
from c2c.champions import continuous_champions, discrete_runs
from c2c.latency.continuous import continuous_champion, time_champion
from c2c.latency.discrete import row_name, time_discrete_champion
from c2c.latency.interpreters import child_programs, interpreter_speedups, python_rows
from c2c.latency.ppo import ppo_rows
from c2c.latency.recorded import CASSETTES, PAPER, llm_rows, paper_rows
from c2c.latency.timing import DEFAULT_REPEATS, DEFAULT_STATES, row
from c2c.texttable import format_table, note

FORMAT = "c2c-latency-1"
RUNS = paths.fixtures() / "runs"
CONTINUOUS = paths.fixtures() / "continuous"


def run(states: int = DEFAULT_STATES, repeats: int = DEFAULT_REPEATS, *, ppo: bool = True,
        runs: Path = RUNS, continuous: Path = CONTINUOUS, cassettes: Path = CASSETTES,
        pythons: Sequence[str] = (), log: Callable[[str], None] = lambda _: None) -> dict:
    """Measure every row; return the JSON-able result (see :func:`table`).

    ``pythons``: other interpreters to time the pure-Python part under (:func:`python_rows`);
    when given, this interpreter is timed the same way first, as their baseline.
    """
    rows, mujoco_states, played_discrete, played_continuous = [], None, [], []
    for path in discrete_runs(runs):
        log(f"playing the champion of {path} to collect its states")
        ch, per_state = time_discrete_champion(path, states, repeats)
        played_discrete.append(ch)
        rows.append(row(row_name(ch), per_state, repeats,
                        note=f"{ch['run']}; object API included; timed in a contained child; "
                             f"episode score {ch['score']}, {ch['ticks']} ticks"))
    for path in continuous_champions(continuous, runs):
        log(f"playing the stored continuous champion {path}")
        ch = continuous_champion(path, states)
        played_continuous.append(ch)
        rows.append(row(f"{ch['task']} {ch['kind']} clip(W @ normalize(phi(o, t)))", time_champion(ch, repeats),
                        repeats, note=f"{ch['file']}; {ch['label']}; timed in a contained child"))
        if mujoco_states is None and ch["task"] == "halfcheetah":
            mujoco_states = [s for s, _ in ch["states"]]
    if ppo:
        log("timing the PPO policies")
        rows += ppo_rows(states, repeats, mujoco_states)
    if pythons:
        programs = child_programs(played_discrete, played_continuous)
        for python in [sys.executable, *pythons]:
            log(f"timing the programs under {python}")
            rows += python_rows(python, programs, repeats)
    rows += llm_rows(cassettes)
    rows += paper_rows()
    return {"format": FORMAT, "states": states, "repeats": repeats, "clock": "time.perf_counter_ns",
            "machine": {"python": platform.python_version(), "executable": sys.executable,
                        "implementation": platform.python_implementation(),
                        "processor": platform.processor() or platform.machine(), "platform": platform.platform()},
            "rows": rows, "ratios": ratios(rows), "interpreters": interpreter_speedups(rows)}


def ratios(rows: list[dict]) -> list[dict]:
    """PPO median / controller median for every measured controller and PPO row."""
    out = []
    for ppo in rows:
        if ppo["kind"] != "ppo" or ppo["source"] != "measured":
            continue
        for c in rows:
            if c["kind"] == "controller" and c["source"] == "measured":
                out.append({"ppo": ppo["name"], "controller": c["name"], "ratio": ppo["median_s"] / c["median_s"]})
    return out


def fmt_s(s: float | None) -> str:
    if s is None:
        return "-"
    if s < 1e-3:
        return f"{s * 1e6:.2f} us"
    if s < 1:
        return f"{s * 1e3:.2f} ms"
    return f"{s:.2f} s"


def table(result: dict) -> str:
    rows = result["rows"]
    lines = note(f"decision latency: {result['states']} states x {result['repeats']} repeats, median per state, "
                 "then median / p5 / p95 across states")
    machine = result.get("machine")
    if machine:
        lines += note(f"measured in {machine['implementation']} {machine['python']} ({machine['executable']})")
    lines += format_table(["row", "source", "median", "p5", "p95"],
                          [[r["name"], r["source"], fmt_s(r["median_s"]), fmt_s(r["p5_s"]), fmt_s(r["p95_s"])]
                           for r in rows], "<<>>>")
    shown = set()
    for r in rows:
        if r["source"] == "skipped" and r["note"] not in shown:
            shown.add(r["note"])
            lines += note(r["note"])
    if result["ratios"]:
        lines.append("ratios (PPO median / controller median):")
        for q in result["ratios"]:
            lines.append(f"  {q['ppo'].split(' (')[0]} / {q['controller']}: {q['ratio']:,.0f}x")
    if result.get("interpreters"):
        lines.append("the same programs under other interpreters (first interpreter's median / this one's):")
        for q in result["interpreters"]:
            lines.append(f"  {q['program']}: {q['python']} ({q['version']}) is {q['speedup']:.2f}x as fast as "
                         f"{q['baseline']}")
    paper = dict(PAPER)
    lines.append(f"paper: PPO / controller = {paper['paper: PPO policy'] / paper['paper: c2c controller (Apple M4 Max)']:.1f}x "
                 "(76.5 us / 11.4 us)")
    return "\n".join(lines)
