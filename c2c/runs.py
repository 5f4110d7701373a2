"""Run records: what was asked, answered, played, fitted and spent, written as it goes.

A run record is one JSON file, rewritten atomically after every change, so an
interrupted run leaves a valid record of everything it had done. It holds
every protocol constant, each LLM exchange by cassette key, each program, each
episode (score, ticks, errors, env steps), the champion, and the totals
(calls, tokens, env steps, wall time split between LLM, env and fitting),
plus the package versions.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import platform
from pathlib import Path
from typing import Any

from c2c.llm.store import Cassette, atomic_write_json
from c2c.memo import package_versions

FORMAT = "c2c-run-1"
TIME_KINDS = ("llm", "env", "fit")


class RunRecordError(Exception):
    pass


class RunRecord:
    def __init__(self, path: str | os.PathLike, data: dict):
        self.path = Path(path)
        self.data = data

    # -- creation / loading ----------------------------------------------------
    @classmethod
    def create(cls, path: str | os.PathLike, *, kind: str, protocol: dict, meta: dict | None = None) -> "RunRecord":
        from c2c import __version__
        data = {
            "format": FORMAT, "kind": kind, "status": "running",
            "created_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "c2c_version": __version__, "python": platform.python_version(),
            "packages": package_versions(), "protocol": protocol, "meta": meta or {},
            "exchanges": [], "programs": [], "episodes": [], "champion": None,
            "totals": {"calls": 0, "input_tokens": 0, "output_tokens": 0, "tokens_estimated": False,
                       "env_steps": 0, "env_steps_before_champion": None,
                       "wall_s": {k: 0.0 for k in TIME_KINDS}},
        }
        record = cls(path, data)
        record.save()
        return record

    @classmethod
    def load(cls, path: str | os.PathLike) -> "RunRecord":
        path = Path(path)
        if path.is_dir():
            path = path / "run.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise RunRecordError(f"no run record at {path}") from None
        except json.JSONDecodeError as e:
            raise RunRecordError(f"{path} is not valid JSON ({e})") from None
        if data.get("format") != FORMAT:
            raise RunRecordError(f"{path} is not a c2c run record (format {data.get('format')!r}, expected {FORMAT})")
        return cls(path, data)

    def save(self) -> None:
        atomic_write_json(self.path, self.data, ensure_ascii=False, allow_nan=False)

    # -- filling ------------------------------------------------------------------
    def add_exchange(self, cassette: Cassette, purpose: str) -> int:
        usage = cassette.response.usage
        entry = {"index": len(self.data["exchanges"]), "key": cassette.key, "purpose": purpose,
                 "source": cassette.provenance.get("source"),
                 "input_tokens": usage.get("input_tokens", 0), "output_tokens": usage.get("output_tokens", 0),
                 "usage_estimated": bool(cassette.provenance.get("usage_estimated")),
                 "latency_s": cassette.provenance.get("latency_s"), "truncated": cassette.response.truncated}
        self.data["exchanges"].append(entry)
        t = self.data["totals"]
        t["calls"] += 1
        t["input_tokens"] += entry["input_tokens"]
        t["output_tokens"] += entry["output_tokens"]
        t["tokens_estimated"] = t["tokens_estimated"] or entry["usage_estimated"]
        self.save()
        return entry["index"]

    def add_program(self, source: str | None, *, exchange: int | None, error: str | None = None,
                    digest: str | None = None) -> int:
        entry = {"index": len(self.data["programs"]), "exchange": exchange, "digest": digest,
                 "source": source, "error": error}
        self.data["programs"].append(entry)
        self.save()
        return entry["index"]

    def add_episode(self, episode: dict) -> int:
        episode = dict(episode, index=len(self.data["episodes"]))
        self.data["episodes"].append(episode)
        self.data["totals"]["env_steps"] += int(episode.get("env_steps") or 0)
        self.save()
        return episode["index"]

    def set_champion(self, champion: dict) -> None:
        self.data["champion"] = champion
        self.save()

    def add_time(self, kind: str, seconds: float) -> None:
        if kind not in TIME_KINDS:
            raise ValueError(f"unknown time kind {kind!r}; use one of {TIME_KINDS}")
        self.data["totals"]["wall_s"][kind] = round(self.data["totals"]["wall_s"][kind] + seconds, 4)

    def finish(self, status: str = "complete") -> None:
        self.data["status"] = status
        self.save()

    # -- reading ---------------------------------------------------------------
    @property
    def episodes(self) -> list[dict]:
        return self.data["episodes"]

    @property
    def programs(self) -> list[dict]:
        return self.data["programs"]

    @property
    def totals(self) -> dict:
        return self.data["totals"]

    def __getitem__(self, key: str) -> Any:
        return self.data[key]
