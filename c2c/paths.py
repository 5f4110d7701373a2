"""Where c2c finds its shipped data (cassettes and fixtures), however it was installed.

In order: an explicit path (``c2c --cassettes DIR`` / ``--fixtures DIR``); the
environment variables ``$C2C_CASSETTES`` / ``$C2C_FIXTURES``; ``cassettes/`` and
``fixtures/`` in the current folder; those of the checkout c2c was imported from;
the copies installed with the package (``c2c/_data/``, in a wheel or a
non-editable ``pip install .``). The installed cassettes are for reading: a run
that records new ones needs a folder of its own (see :func:`writable_cassettes`).
"""
from __future__ import annotations

import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
CHECKOUT = PACKAGE.parent
INSTALLED = PACKAGE / "_data"


def _find(name: str, variable: str, explicit: str | os.PathLike | None) -> Path:
    if explicit:
        return Path(explicit)
    if os.environ.get(variable):
        return Path(os.environ[variable])
    for base in (Path.cwd(), CHECKOUT, INSTALLED):
        if (base / name).is_dir():
            return base / name
    return Path(name)


def cassettes(explicit: str | os.PathLike | None = None) -> Path:
    """The cassette folder (see the module docstring for the order it is looked for in)."""
    return _find("cassettes", "C2C_CASSETTES", explicit)


def fixtures(explicit: str | os.PathLike | None = None) -> Path:
    """The fixtures folder: recorded runs, baselines, latency and transfer results."""
    return _find("fixtures", "C2C_FIXTURES", explicit)


def is_installed_copy(path: str | os.PathLike) -> bool:
    """True if ``path`` lies in the data installed with the package (not a checkout's folder)."""
    try:
        Path(path).resolve().relative_to(INSTALLED.resolve())
    except ValueError:
        return False
    return not (CHECKOUT / "pyproject.toml").is_file()


def cache() -> Path:
    """c2c's cache folder (``$XDG_CACHE_HOME/c2c``, else ``~/.cache/c2c``): the memo, PPO checkpoints."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "c2c"
