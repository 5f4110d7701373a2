"""The cassette store: one pretty-printed JSON file per request key.

``cassettes/<key>.json`` holds the request and response as readable JSON plus
provenance (source, recorded_at, latency_s, usage and whether it is
estimated; for a live recording the base_url it was sent to; for a manual
answer who answered and the sha256 of the prompt text answered). Writes go to
a temporary file in the same folder and are renamed into place, so a reader
never sees half a file and two writers never lose a cassette. Prompts waiting for a manual answer live in ``cassettes/pending/``.
"""
from __future__ import annotations

import datetime as _dt
import difflib
import hashlib
import json
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from c2c.errors import C2CError
from c2c.llm.types import Request, Response, canonical_json, limit_finding, request_key

FORMAT = "c2c-cassette-1"
SOURCES = ("anthropic", "openai", "manual", "scripted")
KEY_ENV_VARS = ("ANTHROPIC_API_KEY", "OPENAI_API_KEY")
CREDENTIAL_PATTERNS = (
    re.compile(r"sk-ant-[A-Za-z0-9_\-]{8,}"),
    re.compile(r"\bsk-(?:proj-|svcacct-|admin-)?[A-Za-z0-9_\-]{20,}"),     # OpenAI's key forms
    re.compile(r'"(x-api-key|authorization|api[_-]?key)"\s*:', re.IGNORECASE),
)
EXPORT_FORMAT = "c2c-prompt-1"


class CassetteError(C2CError):
    """A cassette file is unreadable, inconsistent with its key, or unsafe."""


def default_root() -> Path:
    """The cassette folder :func:`c2c.paths.cassettes` finds: ``$C2C_CASSETTES``, ``./cassettes``,
    the checkout's, or the copy installed with the package."""
    from c2c.paths import cassettes
    return cassettes()


def now_iso() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


@dataclass(frozen=True)
class Cassette:
    """One recorded exchange: what was asked, what came back, and where it came from."""

    key: str
    request: Request
    response: Response
    provenance: dict
    replayed: bool = False      # this use of it was a cache hit, not a call (never written to the file)

    def to_dict(self) -> dict:
        return {"format": FORMAT, "key": self.key, "request": self.request.to_dict(),
                "response": self.response.to_dict(), "provenance": self.provenance}


def atomic_write_json(path: Path | str, data: Any, **dumps_options) -> None:
    """Write ``data`` as JSON (indent 1, a final newline) with :func:`atomic_write_text`."""
    atomic_write_text(Path(path), json.dumps(data, indent=1, **dumps_options) + "\n")


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old or the new file, never a mix."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o644)          # mkstemp makes files private; these are meant to be shared
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:   # bytes exactly as given
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def credential_findings(text: str) -> list[str]:
    """What in ``text`` looks like a credential: key patterns, auth headers, the live key."""
    found = [f"matches {p.pattern!r}" for p in CREDENTIAL_PATTERNS if p.search(text)]
    for name in KEY_ENV_VARS:
        live = os.environ.get(name, "")
        if len(live) >= 8 and live in text:
            found.append(f"contains the value of ${name}")
    return found


class CassetteStore:
    def __init__(self, root: str | os.PathLike | None = None):
        self.root = Path(root) if root is not None else default_root()

    # -- paths -------------------------------------------------------------
    def path(self, key: str) -> Path:
        return self.root / f"{key}.json"

    @property
    def pending_dir(self) -> Path:
        return self.root / "pending"

    def pending_path(self, key: str) -> Path:
        return self.pending_dir / f"{key}.json"

    def prompt_path(self, key: str) -> Path:
        return self.pending_dir / f"{key}.prompt.txt"

    # -- reading -----------------------------------------------------------
    def keys(self) -> list[str]:
        if not self.root.is_dir():
            return []
        return sorted(p.stem for p in self.root.glob("*.json"))

    def __contains__(self, key: str) -> bool:
        return self.path(key).is_file()

    def load(self, key: str) -> Cassette:
        return self._load_file(self.path(key))

    def get(self, key: str) -> Cassette | None:
        path = self.path(key)
        return self._load_file(path) if path.is_file() else None

    def _load_file(self, path: Path) -> Cassette:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise CassetteError(f"{path}: not valid JSON ({e}); delete it or restore it from git") from e
        except UnicodeDecodeError as e:
            raise CassetteError(f"{path}: not UTF-8 text ({e})") from e
        try:
            request = Request.from_dict(data["request"])
            response = Response.from_dict(data["response"])
            provenance = dict(data["provenance"])
        except (KeyError, TypeError, ValueError) as e:
            raise CassetteError(f"{path}: not a c2c cassette ({type(e).__name__}: {e})") from e
        key = request_key(request)
        if path.stem != key or data.get("key") != key:
            raise CassetteError(
                f"{path}: its request no longer matches its key (the request hashes to {key}); "
                "the file was edited or renamed — restore it, or delete it and record again")
        return Cassette(key, request, response, provenance)

    def __iter__(self) -> Iterator[Cassette]:
        for key in self.keys():
            yield self.load(key)

    def resolve(self, prefix: str) -> str:
        """The full key of a recorded or pending cassette from a unique prefix."""
        keys = set(self.keys()) | set(self.pending_keys())
        if prefix in keys:
            return prefix
        hits = sorted(k for k in keys if k.startswith(prefix))
        if len(hits) == 1:
            return hits[0]
        if not hits:
            raise KeyError(f"no cassette or pending prompt has a key starting with {prefix!r} in {self.root}")
        raise KeyError(f"key prefix {prefix!r} is ambiguous: {', '.join(hits[:5])}")

    # -- writing -----------------------------------------------------------
    def _check_writable(self) -> None:
        from c2c.paths import is_installed_copy
        if is_installed_copy(self.root):
            raise CassetteError(f"{self.root} holds the cassettes installed with c2c, for replay only; to record "
                                "new exchanges, give a folder of your own: C2C_CASSETTES=DIR or c2c --cassettes DIR")

    def save(self, request: Request, response: Response, *, source: str,
             latency_s: float | None, usage_estimated: bool, note: str | None = None,
             extra: dict | None = None) -> Cassette:
        """Store one exchange; ``extra`` adds provenance fields (base_url, answered_by, prompt_sha256...)."""
        if source not in SOURCES:
            raise ValueError(f"unknown cassette source {source!r}; known: {', '.join(SOURCES)}")
        from c2c import __version__
        key = request_key(request)
        provenance = {"source": source, "recorded_at": now_iso(),
                      "latency_s": None if latency_s is None else round(latency_s, 4),
                      "usage": dict(response.usage), "usage_estimated": usage_estimated,
                      "c2c_version": __version__}
        if note:
            provenance["note"] = note
        provenance.update({k: v for k, v in (extra or {}).items() if v is not None})
        cassette = Cassette(key, request, response, provenance)
        self._check_writable()
        text = json.dumps(cassette.to_dict(), indent=2, ensure_ascii=False, sort_keys=False) + "\n"
        problems = credential_findings(text)
        if problems:
            raise CassetteError(f"refusing to store cassette {key}: it {'; '.join(problems)}")
        atomic_write_text(self.path(key), text)
        return cassette

    # -- pending manual prompts -------------------------------------------
    def add_pending(self, request: Request) -> str:
        self._check_writable()
        key = request_key(request)
        atomic_write_text(self.prompt_path(key), request.prompt_text())
        atomic_write_text(self.pending_path(key), json.dumps(
            {"key": key, "request": request.to_dict(), "created_at": now_iso()}, indent=2,
            ensure_ascii=False) + "\n")
        return key

    def pending_keys(self) -> list[str]:
        if not self.pending_dir.is_dir():
            return []
        return sorted(p.stem for p in self.pending_dir.glob("*.json"))

    def pending_request(self, key: str) -> Request:
        path = self.pending_path(key)
        if not path.is_file():
            raise KeyError(f"no prompt is pending under key {key} (see `c2c llm pending`)")
        try:
            request = Request.from_dict(json.loads(path.read_text(encoding="utf-8"))["request"])
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as e:
            raise CassetteError(f"{path}: not a pending c2c prompt ({type(e).__name__}: {e}); delete it and "
                                "run the command that asked again") from e
        if request_key(request) != key:
            raise CassetteError(f"{path}: its request hashes to {request_key(request)}, not {key}; the file "
                                "was edited: delete it and run the command that asked again")
        return request

    def export_pending(self, directory: str | os.PathLike) -> list[Path]:
        """Write each pending prompt to ``DIR/<key>.txt`` (its exact text) with a ``DIR/<key>.json`` sidecar.

        The text is :meth:`Request.prompt_text`: a one-message request without a
        system prompt is that message byte for byte; otherwise ``[system]``,
        ``[user]`` and ``[assistant]`` headers each on their own line, followed
        by the text, parts separated by one blank line. The sidecar holds the
        key, provider, model, max_tokens, stop_sequences, sample and the sha256
        of the text file's bytes, which ``c2c llm answer --sidecar`` checks.
        """
        directory = Path(directory)
        written = []
        for key in self.pending_keys():
            request = self.pending_request(key)
            text = request.prompt_text()
            data = text.encode("utf-8")
            atomic_write_text(directory / f"{key}.txt", text)
            atomic_write_text(directory / f"{key}.json", json.dumps(
                {"format": EXPORT_FORMAT, "key": key, "provider": request.provider, "model": request.model,
                 "max_tokens": request.max_tokens, "stop_sequences": list(request.stop_sequences),
                 "sample": request.sample, "chars": len(text), "bytes": len(data),
                 "sha256": hashlib.sha256(data).hexdigest(), "text_file": f"{key}.txt",
                 "answer_with": f"c2c llm answer {key} REPLY.txt --answered-by NAME "
                                f"--sidecar {directory / f'{key}.json'}"},
                indent=2, ensure_ascii=False) + "\n")
            written.append(directory / f"{key}.txt")
        return written

    def clear_pending(self, key: str) -> None:
        for p in (self.pending_path(key), self.prompt_path(key)):
            try:
                p.unlink()
            except FileNotFoundError:
                pass

    # -- checks --------------------------------------------------------------
    def verify(self) -> list[str]:
        """Every integrity problem in the store, one line each naming the file; [] when all is well.

        Integrity: the file parses, matches its key, holds no credential. Whether
        a reply obeys its request's limits is a separate check: :meth:`limit_findings`.
        """
        problems = []
        if not self.root.is_dir():
            return problems
        for path in sorted(self.root.glob("*.json")):
            try:
                self._load_file(path)
            except CassetteError as e:
                problems.append(str(e))
                continue
            found = credential_findings(path.read_text(encoding="utf-8"))
            if found:
                problems.append(f"{path}: holds a credential ({'; '.join(found)}); delete it and record again")
        return problems

    def limit_findings(self) -> list[str]:
        """Cassettes whose reply the API could not have returned for their request, one line each.

        A reply longer than the request's ``max_tokens`` (by
        :func:`~c2c.llm.types.estimate_tokens`, or by the reported count for an
        API recording) that is not marked truncated, or one that contains a stop
        sequence. Files that fail :meth:`verify` are skipped here.
        """
        found = []
        for key in self.keys():
            try:
                c = self.load(key)
            except CassetteError:
                continue
            why = limit_finding(c.request, c.response,
                                usage_estimated=c.provenance.get("usage_estimated", True) is not False)
            if why:
                found.append(f"{self.path(key)}: {why}")
        return found

    def nearest(self, request: Request) -> tuple[Cassette, list[str]] | None:
        """The recorded request most like ``request`` and the list of what differs."""
        best, best_score = None, -1.0
        target = canonical_json(request.to_dict()).decode()
        for key in self.keys():
            try:
                c = self.load(key)
            except CassetteError:
                continue
            score = difflib.SequenceMatcher(None, target, canonical_json(c.request.to_dict()).decode(),
                                            autojunk=False).quick_ratio()
            if score > best_score:
                best, best_score = c, score
        if best is None:
            return None
        return best, describe_differences(best.request, request)


def describe_differences(recorded: Request, asked: Request) -> list[str]:
    """Field-by-field differences between two requests, with the first differing text shown."""
    out = []
    a, b = recorded.to_dict(), asked.to_dict()
    for field in a:
        if field == "messages":
            continue
        if a[field] != b[field]:
            out.append(f"{field}: recorded {a[field]!r}, asked {b[field]!r}")
    am, bm = a["messages"], b["messages"]
    if len(am) != len(bm):
        out.append(f"messages: recorded {len(am)}, asked {len(bm)}")
    for i, (x, y) in enumerate(zip(am, bm)):
        if x == y:
            continue
        if x["role"] != y["role"]:
            out.append(f"messages[{i}].role: recorded {x['role']!r}, asked {y['role']!r}")
        xs, ys = x["content"], y["content"]
        if xs != ys:
            at = next((j for j, (p, q) in enumerate(zip(xs, ys)) if p != q), min(len(xs), len(ys)))
            line = xs.count("\n", 0, at) + 1
            out.append(f"messages[{i}].content first differs at character {at} (line {line}): "
                       f"recorded {xs[max(0, at - 30):at + 50]!r} vs asked {ys[max(0, at - 30):at + 50]!r}")
    return out
