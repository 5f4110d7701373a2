"""Finding the stored champions (recorded discrete runs, continuous champion files), and playing one again.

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


def play_discrete_champion(rec, keep_states: int = 0):
    """One episode of a recorded run's champion, played again in the sandbox with the run's protocol.

    ``rec`` is a :class:`c2c.runs.RunRecord` (or a path to one). The episode uses the
    run's game, env options, reset seed and fallback, and the time limits of the
    env's episode cap, so it replays the champion's recorded episode. Returns the
    :class:`c2c.rollout.Episode` (``keep_states`` > 0 also keeps that many visited states).
    """
    from c2c import sandbox
    from c2c.discrete import episode_cap
    from c2c.envs import make
    from c2c.rollout import play_contained
    from c2c.runs import RunRecord
    rec = rec if isinstance(rec, RunRecord) else RunRecord.load(rec)
    p = rec["protocol"]
    source = rec.programs[rec["champion"]["program"]]["source"]
    env = make(p["game"], **p["env_options"])
    return play_contained(source, lambda: env, seed=p["seed"], fallback=p["fallback"],
                          limits=sandbox.Limits.for_cap(episode_cap(env)), keep_states=keep_states)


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
