"""Run records: what was asked, answered, played, fitted and spent, written as it goes.

A run record is one JSON file, rewritten atomically after every change, so an
interrupted run leaves a valid record of everything it had done. It holds
every protocol constant, each LLM exchange by cassette key, each program, each
episode (score, ticks, errors, env steps), the champion, and the totals
(calls, tokens, env steps, wall time split between LLM, env and fitting),
plus the package versions.

Wall time is what this machine spent, summed over every session of the run:
when a run that stopped before the end (interrupted, or pending a manual
answer) is started again at the same path with the same protocol, the new
record starts from the old one's ``wall_s`` instead of zero (``sessions``
counts them). Time spent on LLM calls answered from a cassette (a replay, not
a call) is booked as ``llm_replayed``, never as ``llm``: a replayed run does
not claim the cost of the recording. Each exchange keeps the latency the
recording took (``latency_s``) and whether this use of it was ``replayed``.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import platform
from pathlib import Path
from typing import Any

from c2c.errors import C2CError
from c2c.llm.store import Cassette, atomic_write_json
from c2c.memo import package_versions

FORMAT = "c2c-run-1"
TIME_KINDS = ("llm", "env", "fit", "llm_replayed")
RESUMABLE = ("running", "interrupted", "pending")      # statuses of a run that did not reach its end


class RunRecordError(C2CError):
    """A run folder or record that is missing, unreadable or malformed."""


class RunRecord:
    def __init__(self, path: str | os.PathLike, data: dict):
        self.path = Path(path)
        self.data = data
        self._llm_s_since_exchange = 0.0     # LLM time not yet booked to an exchange
        self.previous: dict | None = None    # the unfinished run of the same protocol this one continues

    # -- creation / loading ----------------------------------------------------
    @classmethod
    def create(cls, path: str | os.PathLike, *, kind: str, protocol: dict, meta: dict | None = None) -> "RunRecord":
        """A new record at ``path``; it continues the wall-time totals of an unfinished run of the same protocol."""
        from c2c import __version__
        previous = cls._unfinished(Path(path), kind, protocol)
        data = {
            "format": FORMAT, "kind": kind, "status": "running",
            "created_at": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "c2c_version": __version__, "python": platform.python_version(),
            "packages": package_versions(), "protocol": protocol, "meta": meta or {},
            "exchanges": [], "programs": [], "episodes": [], "champion": None,
            "totals": {"calls": 0, "input_tokens": 0, "output_tokens": 0, "tokens_estimated": False,
                       "env_steps": 0, "env_steps_before_champion": None,
                       "wall_s": {k: 0.0 for k in TIME_KINDS if k != "llm_replayed"}},
            "sessions": 1,
        }
        if previous is not None:
            for k, v in previous["totals"].get("wall_s", {}).items():
                data["totals"]["wall_s"][k] = round(float(v), 4)
            data["sessions"] = int(previous.get("sessions", 1)) + 1
            data["first_created_at"] = previous.get("first_created_at", previous.get("created_at"))
        record = cls(path, data)
        record.previous = previous
        record.save()
        return record

    @staticmethod
    def _unfinished(path: Path, kind: str, protocol: dict) -> dict | None:
        """The record already at ``path`` if it is an unfinished run of this kind and protocol.

        The protocol is compared as stored (JSON), without ``llm_mode``: a run
        begun in manual mode may be finished in record mode.
        """
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
            same = json.loads(json.dumps(protocol, allow_nan=False))
        except (OSError, ValueError):
            return None
        if not isinstance(old, dict) or old.get("format") != FORMAT or old.get("kind") != kind:
            return None
        if old.get("status") not in RESUMABLE:
            return None
        def drop_mode(p):
            return {k: v for k, v in p.items() if k != "llm_mode"} if isinstance(p, dict) else p
        return old if drop_mode(old.get("protocol")) == drop_mode(same) else None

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
        """Book one exchange. LLM time added since the previous exchange was spent on this one:
        when the cassette was a replay (a store hit), it moves from ``llm`` to ``llm_replayed``."""
        usage = cassette.response.usage
        entry = {"index": len(self.data["exchanges"]), "key": cassette.key, "purpose": purpose,
                 "source": cassette.provenance.get("source"), "provider": cassette.request.provider,
                 "model": cassette.request.model, "answered_by": answered_by(cassette),
                 "input_tokens": usage.get("input_tokens", 0), "output_tokens": usage.get("output_tokens", 0),
                 "usage_estimated": bool(cassette.provenance.get("usage_estimated")),
                 "latency_s": cassette.provenance.get("latency_s"), "replayed": bool(cassette.replayed),
                 "truncated": cassette.response.truncated}
        self.data["exchanges"].append(entry)
        wall = self.data["totals"]["wall_s"]
        moved = round(self._llm_s_since_exchange, 4)
        if cassette.replayed and moved:
            wall["llm"] = max(0.0, round(wall["llm"] - moved, 4))
            wall["llm_replayed"] = round(wall.get("llm_replayed", 0.0) + moved, 4)
        self._llm_s_since_exchange = 0.0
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

    def put(self, key: str, value: Any) -> None:
        """Set one top-level field of the kind's own (a continuous run's ``samples``, ``selection``, ...)."""
        if key in ("format", "kind", "status", "exchanges", "programs", "episodes", "champion", "totals"):
            raise ValueError(f"{key!r} is kept by RunRecord itself; use its methods")
        self.data[key] = value
        self.save()

    def add_fit(self, entry: dict, *, continued: bool = False) -> dict:
        """Book one ARS fit of a continuous run (``continued``: taken over from the unfinished run)."""
        fits = self.data.setdefault("fits", [])
        entry = {"index": len(fits), **{k: v for k, v in entry.items() if k != "index"}}
        fits.append(entry)
        self.data["totals"]["env_steps"] += int(entry["total_env_steps"])
        if continued:
            self.data["meta"]["fits_continued"] = self.data["meta"].get("fits_continued", 0) + 1
        self.save()
        return entry

    def add_time(self, kind: str, seconds: float) -> None:
        """Add wall time of one kind. "llm" time is booked to the next exchange (see :meth:`add_exchange`)."""
        if kind not in TIME_KINDS:
            raise ValueError(f"unknown time kind {kind!r}; use one of {TIME_KINDS}")
        wall = self.data["totals"]["wall_s"]
        wall[kind] = round(wall.get(kind, 0.0) + seconds, 4)
        if kind == "llm":
            self._llm_s_since_exchange += seconds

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


def answered_by(cassette: Cassette) -> str:
    """Who wrote a cassette's reply: the API's model for a recording, provenance ``answered_by`` for a
    manual answer ("unknown (manual)" for manual cassettes stored before it was recorded)."""
    p = cassette.provenance
    if p.get("answered_by"):
        return str(p["answered_by"])
    if p.get("source") == "manual":
        return "unknown (manual)"
    return cassette.response.model or f"unknown ({p.get('source', '?')})"
