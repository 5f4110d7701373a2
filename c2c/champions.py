"""Finding the stored champions: recorded discrete runs, and continuous champion files.

Shared by ``c2c results`` and ``c2c latency`` (and the notebooks), which read the
same fixtures. Defaults come from :func:`c2c.paths.fixtures`.
"""
from __future__ import annotations

import json
from pathlib import Path

from c2c import paths


def discrete_runs(root: Path | None = None) -> list[Path]:
    """Recorded discrete runs with a champion (their run.json), in name order."""
    from c2c.runs import RunRecord, RunRecordError
    root = paths.fixtures() / "runs" if root is None else Path(root)
    out = []
    for path in sorted(root.glob("*/run.json")):
        try:
            rec = RunRecord.load(path)
        except RunRecordError:
            continue
        if rec["kind"] == "discrete" and rec["champion"]:
            out.append(path)
    return out


def continuous_champions(root: Path | None = None, runs: Path | None = None) -> list[Path]:
    """Stored continuous champions: the recorded runs' champion/baseline files first, then
    fixtures/continuous/*.json for any (task, features) no recorded run covers."""
    from c2c.continuous import CHAMPION_FORMAT
    root = paths.fixtures() / "continuous" if root is None else Path(root)
    runs = paths.fixtures() / "runs" if runs is None else Path(runs)
    found, covered = [], set()
    candidates = sorted(runs.glob("*/champion.json")) + sorted(runs.glob("*/baseline.json")) + sorted(root.glob("*.json"))
    for path in candidates:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if data.get("format") != CHAMPION_FORMAT:
            continue
        what = (data.get("task"), data.get("features"))
        if what in covered:
            continue
        covered.add(what)
        found.append(path)
    return found
