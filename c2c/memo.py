"""A local memo for deterministic, expensive work (an episode of program P on env E with seed S).

It only makes re-runs fast: results are the same without it. Entries are
stored with diskcache's ``JSONDisk`` (no pickles, so a memo file can never run
code when read) and keyed by their content plus the c2c version and the
versions of the packages that decide what an environment does.
"""
from __future__ import annotations

import hashlib
import os
from functools import lru_cache
from importlib import metadata
from pathlib import Path
from typing import Any, Callable

from c2c import paths
from c2c.llm.types import canonical_json

ENV_PACKAGES = ("gymnasium", "mujoco", "ale-py", "ocatari", "numpy")


@lru_cache(maxsize=1)
def package_versions() -> dict[str, str | None]:
    out = {}
    for name in ENV_PACKAGES + ("anthropic",):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def default_directory() -> Path:
    env = os.environ.get("C2C_MEMO_DIR")
    if env:
        return Path(env)
    return paths.cache() / "memo"


def enabled() -> bool:
    return os.environ.get("C2C_MEMO", "on").lower() not in ("0", "off", "false", "no")


class Memo:
    def __init__(self, directory: str | os.PathLike | None = None):
        import diskcache
        self.directory = Path(directory) if directory is not None else default_directory()
        self._cache = diskcache.Cache(str(self.directory), disk=diskcache.JSONDisk,
                                      disk_compress_level=6)

    @staticmethod
    def key(kind: str, content: dict) -> str:
        from c2c import __version__
        versions = {k: v for k, v in package_versions().items() if k in ENV_PACKAGES}
        blob = canonical_json({"kind": kind, "content": content, "c2c": __version__, "packages": versions})
        return f"{kind}:{hashlib.sha256(blob).hexdigest()[:40]}"

    def get(self, kind: str, content: dict) -> Any | None:
        """The stored value, or None (always None with ``C2C_MEMO=off``)."""
        if not enabled():
            return None
        return self._cache.get(self.key(kind, content))

    def put(self, kind: str, content: dict, value: Any) -> None:
        """Store ``value`` (nothing is stored with ``C2C_MEMO=off``)."""
        if enabled():
            self._cache.set(self.key(kind, content), value)

    def get_or_compute(self, kind: str, content: dict, compute: Callable[[], Any]) -> Any:
        if not enabled():
            return compute()
        key = self.key(kind, content)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        value = compute()
        self._cache.set(key, value)
        return value

    def __len__(self) -> int:
        return len(self._cache)

    def clear(self) -> int:
        return self._cache.clear()

    def close(self) -> None:
        self._cache.close()
