"""Other interpreters: the pure-Python part timed again under another CPython (``--python PATH``).

Each discrete champion's ``policy(state)`` and each feature map's ``phi(o, t)``
are sent as JSON to a child process of the other interpreter, which imports only
the standard library and c2c's stdlib-only modules and times each program in a
contained child of its own, as here.
"""
from __future__ import annotations

import json
import platform
import subprocess
import sys
from typing import Sequence

from c2c import paths
from c2c.latency.discrete import row_name
from c2c.latency.timing import DEFAULT_REPEATS, skipped, summarize, time_program

ROOT = paths.CHECKOUT          # where the c2c package is imported from (the child puts it on sys.path)


def this_interpreter() -> dict:
    return {"implementation": platform.python_implementation(), "version": platform.python_version(),
            "executable": sys.executable}


def child_programs(discrete: Sequence[dict], continuous: Sequence[dict]) -> list[dict]:
    """What a child interpreter times: each discrete champion's ``policy`` and each feature map's ``terms``.

    ``discrete`` items come from :func:`discrete_champion`, ``continuous`` items from
    :func:`continuous_champion` (the raw-observation baselines have no program and are left out).
    """
    out = [{"name": row_name(ch), "kind": "controller", "entry": "policy",
            "source": ch["source"], "args": [[s] for s in ch["states"]],
            "conventions": ch.get("conventions", "c2c")} for ch in discrete]
    for ch in continuous:
        if ch.get("source") is not None:
            out.append({"name": f"{ch['task']} feature map phi(o, t) only", "kind": "feature map", "entry": "terms",
                        "source": ch["source"], "args": [[s, t] for s, t in ch["states"]]})
    return out


_CHILD = "import sys; sys.path.insert(0, sys.argv[1]); from c2c.latency import _time_in_child; _time_in_child()"


def python_rows(python: str, programs: Sequence[dict], repeats: int = DEFAULT_REPEATS,
                timeout_s: float = 900.0) -> list[dict]:
    """``programs`` (see :func:`child_programs`) timed by the same protocol in a child process of ``python``.

    The child imports only the standard library and c2c's stdlib-only modules; each
    program is checked and timed there in a contained child of its own, as here.
    Rows are skipped, saying why, if ``python`` cannot run the child.
    """
    def all_skipped(why: str) -> list[dict]:
        return [dict(skipped(f"{p['name']} [{python}]", p["kind"], why), python={"executable": python})
                for p in programs]
    job = json.dumps({"repeats": repeats, "programs": [{**{k: p[k] for k in ("entry", "source", "args")},
                                                         "conventions": p.get("conventions", "c2c")}
                                                        for p in programs]})
    try:
        done = subprocess.run([python, "-c", _CHILD, str(ROOT)], input=job, capture_output=True, text=True,
                              timeout=timeout_s)
    except (OSError, subprocess.TimeoutExpired) as e:
        return all_skipped(f"{python} could not time the programs: {type(e).__name__}: {e}")
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no error output)"])[-1]
        return all_skipped(f"{python} could not time the programs (exit {done.returncode}): {last}; "
                           "it needs CPython 3.11 or newer")
    reply = json.loads(done.stdout)
    where = {k: reply[k] for k in ("implementation", "version", "executable")}
    label = f"{where['implementation']} {where['version']} {python}"
    return [{"name": f"{p['name']} [{label}]", "kind": p["kind"], "source": "measured",
             "states": len(per_state), "repeats": repeats, **summarize(per_state),
             "note": f"timed in a child process of {where['executable']}", "python": where}
            for p, per_state in zip(programs, reply["per_state_ns"])]


def _time_in_child() -> None:
    """The child's side of :func:`python_rows`: programs as JSON on stdin, per-state medians as JSON on stdout."""
    from c2c import program
    job = json.load(sys.stdin)
    per_state = []
    for p in job["programs"]:
        program.check(p["source"], p["entry"], 1 if p["entry"] == "policy" else 2)
        per_state.append(time_program(p["source"], p["entry"], p["args"], job["repeats"], p.get("conventions", "c2c")))
    json.dump({**this_interpreter(), "per_state_ns": per_state}, sys.stdout)


def interpreter_speedups(rows: Sequence[dict]) -> list[dict]:
    """For each program timed under several interpreters: each one's median against the first one's."""
    by_program: dict[str, list[dict]] = {}
    for r in rows:
        if r.get("python") and r["source"] == "measured":
            by_program.setdefault(r["name"].rsplit(" [", 1)[0], []).append(r)
    out = []
    for program_name, timed in by_program.items():
        base = timed[0]
        for r in timed[1:]:
            out.append({"program": program_name, "baseline": base["python"]["executable"],
                        "python": r["python"]["executable"], "version": r["python"]["version"],
                        "speedup": base["median_s"] / r["median_s"]})
    return out
