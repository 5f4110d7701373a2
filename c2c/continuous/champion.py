"""Stored continuous champions: writing, loading and checking one, playing it again, its table.

A champion (``champion.json``, or ``baseline.json`` for the raw-observation
baseline, format ``c2c-continuous-champion-1``) holds everything needed to play
it again: the task and env options, the map's source and term count, ``W``, the
normalizer, and what it scored.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from c2c import ars, program, sandbox
from c2c.continuous.config import TERMS, make_env
from c2c.continuous.fitting import evaluate

CHAMPION_FORMAT = "c2c-continuous-champion-1"


def champion_dict(task: str, source: str | None, fit: ars.Fit, *, m: int, ars_config: ars.ARSConfig,
                  validation: dict | None, test: dict | None, env_options: dict | None = None,
                  **extra: Any) -> dict:
    """A stored champion: everything needed to play it again and what it scored."""
    return {"format": CHAMPION_FORMAT, "task": task, "env_options": dict(env_options or {}),
            "features": "feature_map" if source is not None else "raw_observation",
            "source": source, "terms": m if source is not None else None,
            "W": fit.W.tolist(), "normalizer": fit.normalizer.to_dict(), "ars": ars_config.to_dict(),
            "best_probe": fit.best_probe, "best_iteration": fit.best_iteration,
            "fit_env_steps": fit.env_steps, "fit_episodes": fit.episodes,
            "validation": validation, "test": test, **extra}


def load_champion(path: str | Path, env_version: str | None = None) -> dict:
    """A stored champion, checked (``champion_problem``); :class:`c2c.errors.BadValue` says what is wrong.

    ``env_version`` (``"v4"`` or ``"v5"``) replaces the env version the champion was stored with.
    """
    from c2c.errors import BadValue, read_text
    path = Path(path)
    if path.is_dir():
        path = path / "champion.json"
    try:
        data = json.loads(read_text(path, "stored champion (champion.json or baseline.json)"))
    except json.JSONDecodeError as e:
        raise BadValue(f"{path} is not valid JSON ({e})") from None
    if not isinstance(data, dict) or data.get("format") != CHAMPION_FORMAT:
        found = data.get("format") if isinstance(data, dict) else type(data).__name__
        raise BadValue(f"{path} is not a stored continuous champion (format {found!r}, "
                       f"expected {CHAMPION_FORMAT!r})")
    if env_version is not None:
        options = {k: v for k, v in (data.get("env_options") or {}).items() if k != "version"}
        data["env_options"] = options if env_version == "v5" else {**options, "version": env_version}
    problem = champion_problem(data)
    if problem:
        raise BadValue(f"{path}: {problem}")
    return data


def champion_problem(champion: dict) -> str | None:
    """None if the champion can be played, else what is wrong: its task, env options, feature
    kind, source and term count, the shape of W against the task's action count and the map's
    term count (or the raw observation's size), the normalizer's length."""
    from c2c.envs.mujoco import TASKS
    task, options = champion.get("task"), champion.get("env_options") or {}
    if task not in TASKS:
        return f"unknown task {task!r} (the MuJoCo tasks are: {', '.join(TASKS)})"
    if not isinstance(options, dict):
        return f"env_options must be a JSON object, got {type(options).__name__}"
    features, source, terms = champion.get("features"), champion.get("source"), champion.get("terms")
    if features == "feature_map":
        if not isinstance(source, str) or not source.strip():
            return "a feature-map champion needs its map's source (a string)"
        if not isinstance(terms, int) or isinstance(terms, bool) or terms < 1:
            return f"a feature-map champion needs its term count (a positive integer), got {terms!r}"
    elif features == "raw_observation":
        if source is not None:
            return "a raw-observation champion has no source (source must be null)"
    else:
        return f"features must be 'feature_map' or 'raw_observation', got {features!r}"
    try:
        env = make_env(task, options)
    except (TypeError, ValueError) as e:
        return f"its env options do not build {task}: {e}"
    actions, size, version = env.action_space.shape[0], len(env.names), env.version
    env.close()
    width = terms if features == "feature_map" else size
    what = f"{terms} terms" if features == "feature_map" else f"the {size} values of the raw observation"
    try:
        W = np.asarray(champion.get("W"), dtype=np.float64)
    except (TypeError, ValueError):
        return "W is not a matrix of numbers"
    if W.shape != (actions, width):
        return (f"W has shape {W.shape}, but {task} ({version}) has {actions} action(s) and this champion "
                f"{what}: W must be {actions} x {width} (one row per action, one column per feature)")
    if not np.isfinite(W).all():
        return "W holds non-finite values"
    norm = champion.get("normalizer")
    if not isinstance(norm, dict) or not {"n", "mean", "S", "varied"} <= set(norm):
        return "the normalizer must be an object with n, mean, S and varied"
    for key in ("mean", "S", "varied"):
        if not isinstance(norm[key], list) or len(norm[key]) != width:
            length = len(norm[key]) if isinstance(norm[key], list) else type(norm[key]).__name__
            return f"the normalizer's {key} has length {length}, but W has {width} columns"
    return None


def evaluate_champion(champion: dict, seeds: Sequence[int], executor=None) -> dict:
    source = champion["source"]
    if source is not None:
        error = program_error(source)
        if error:
            raise program.ProgramError(error)
    return evaluate(champion["task"], source, np.asarray(champion["W"]),
                    ars.Normalizer.from_dict(champion["normalizer"]), seeds, executor,
                    m=champion["terms"] or TERMS, env_options=champion.get("env_options"))


def program_error(source: str) -> str | None:
    try:
        sandbox.trial(source, "terms", 2)
    except program.ProgramError as e:
        return str(e)
    return None


def eval_table(champion: dict, result: dict) -> str:
    lines = [f"{champion['task']}: {champion['features'].replace('_', ' ')}",
             f"{'seed':>6} {'return':>10} {'steps':>6} {'displacement':>13}  end", "-" * 46]
    for s, r, n, d, e in zip(result["seeds"], result["returns"], result["steps"], result["displacements"],
                             result["errors"]):
        disp = f"{d:.2f}" if d is not None else "-"
        lines.append(f"{s:>6} {r:>10.2f} {n:>6} {disp:>13}  {e or ''}")
    failed = [e for e in result["errors"] if e]
    if failed and len(failed) == len(result["errors"]):
        lines.append(f"every episode failed ({len(failed)} of {len(failed)}): no median return. "
                     f"The first error: {failed[0]}")
        return "\n".join(lines)
    lines.append(f"median return {result['median_return']:.2f}"
                 + (f", median displacement {result['median_displacement']:.2f} m, median mean velocity "
                    f"{result['median_velocity']:.3f} m/s" if "median_displacement" in result else ""))
    if failed:
        lines.append(f"{len(failed)} of {len(result['errors'])} episodes failed: their returns stop at the "
                     f"failure and count in the median. The first error: {failed[0]}")
    return "\n".join(lines)
