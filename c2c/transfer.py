"""The Flappy Bird dynamics-transfer study: a fixed program on eight changed games.

For each dynamics change (:data:`c2c.envs.flappy.VARIANTS`) the program is first
played unchanged (zero-shot, 20,000-tick cap); where it dies before the cap, its
numeric constants are refitted (:mod:`c2c.refit`) with no LLM call, and the
refitted program is reported with the env steps the search spent and the
constants it moved.

    c2c transfer fixtures/runs/flappy fixtures/runs/flappy-2 fixtures/runs/flappy-3 \\
        --refit coordinate cma --cma-budget 400000 --out fixtures/transfer/flappy.json

Several programs (the paper studies three independently synthesized champions)
are studied one after the other, each on every change; the stored file
(format ``c2c-transfer-2``) keeps one entry per champion under ``champions``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from c2c import refit as _refit
from c2c.envs.flappy import MAX_TICKS, VARIANTS
from c2c.parallel import make_executor

ALL_EIGHT = tuple(VARIANTS)
FORMAT = "c2c-transfer-2"                 # -1 held one program (its keys at the top level)
PROGRAM_CHECK_TIME_S = 10.0


def zero_shot(source: str, variants: Sequence[str], executor, cap: int = MAX_TICKS) -> dict[str, dict]:
    """One unchanged rollout per variant (one ordered batch)."""
    results = executor.map(_refit.survival, [(source, v, cap) for v in variants])
    return dict(zip(variants, results))


def transfer(program_source: str, variants: Sequence[str] = ALL_EIGHT, refit: str = "coordinate",
             budget: int | None = None, executor=None, cap: int = MAX_TICKS, progress: bool = False) -> dict:
    """Zero-shot survival on each variant, and a refit of every cell that fails before ``cap``.

    ``budget`` is in env steps per refitted cell (required for ``cma``; for
    ``coordinate`` None means the full two passes). Returns a JSON-able dict
    with one row per variant; :func:`table` formats it.
    """
    from c2c import sandbox
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown:
        raise ValueError(f"unknown variant(s) {', '.join(unknown)}; valid ones are: {', '.join(VARIANTS)}")
    if refit not in _refit.METHODS:
        raise ValueError(f"unknown refit method {refit!r}; use one of: {', '.join(_refit.METHODS)}")
    # module-level code runs first in a contained child; every rollout then runs in a child of its own
    sandbox.trial(program_source, limits=sandbox.Limits(time_s=PROGRAM_CHECK_TIME_S))
    own = executor is None
    executor = executor or make_executor("process")
    try:
        frozen = zero_shot(program_source, list(variants), executor, cap)
        rows = []
        for v in variants:
            z = frozen[v]
            row = {"variant": v, "zero_shot": z["ticks"], "zero_shot_end": z["end"],
                   "refit": None, "env_steps": 0, "moved": [], "refit_end": None}
            if z["ticks"] < cap:
                r = _refit.refit(program_source, v, refit, budget=budget, executor=executor, cap=cap,
                                 progress=progress)
                row.update(refit=r.after, env_steps=r.env_steps, rollouts=r.rollouts, moved=r.moved,
                           source=r.source, errors=r.errors)
            rows.append(row)
    finally:
        if own:
            executor.close()
    return {"method": refit, "budget": budget, "cap": cap, "rows": rows}


def table(study: dict) -> str:
    """The study as a text table: variant, zero-shot ticks, refit ticks, env steps, constants moved."""
    head = f"{'variant':<9} {'zero-shot':>9} {'refit':>7} {'env steps':>11}  constants moved"
    lines = [f"refit: {study['method']}" + (f", budget {study['budget']:,} env steps per cell"
                                           if study.get("budget") else ", full two passes"), head]
    for r in study["rows"]:
        refitted = "-" if r["refit"] is None else str(r["refit"])
        moved = _refit.format_moved(r["moved"]) if r["refit"] is not None else "(survives unchanged)"
        lines.append(f"{r['variant']:<9} {r['zero_shot']:>9} {refitted:>7} {r['env_steps']:>11,}  {moved}")
    return "\n".join(lines)


def load_program(path: str | Path) -> str:
    """A program's source: a run folder's or run.json's champion, or a .py file."""
    from c2c.program import extract_code
    path = Path(path)
    if path.is_dir() or path.suffix == ".json":
        from c2c.runs import RunRecord
        rec = RunRecord.load(path)
        if not rec["champion"]:
            raise ValueError(f"{rec.path} has no champion yet")
        return rec.programs[rec["champion"]["program"]]["source"]
    return extract_code(path.read_text(encoding="utf-8"))


def champions(data: dict) -> list[dict]:
    """The studied programs of a stored transfer file, old single-program files included."""
    if data.get("format") == "c2c-transfer-1":
        return [{"from": data["program"]["from"], "source": data["program"]["source"], "studies": data["studies"]}]
    if data.get("format") != FORMAT:
        raise ValueError(f"not a c2c transfer file (format {data.get('format')!r}, expected {FORMAT})")
    return data["champions"]
