"""Errors written for people, and the exit codes of the ``c2c`` command.

Library code raises a :class:`C2CError` (or one of its kinds) when the input is
wrong: its message says what was wrong and what to do. The command prints that
message as one line and exits with the error's ``exit_code``; ``c2c --debug``
shows the traceback instead. Each kind also derives from the builtin exception
a Python caller would expect (``KeyError`` for an unknown name, ``TypeError``
for an option a function does not take, ``ValueError`` for a bad value), so
``except ValueError`` keeps working.
"""
from __future__ import annotations

EXIT_OK = 0
EXIT_CHECK_FAILED = 1      # the command ran, and what it checks does not hold (a replay that differs)
EXIT_BAD_INPUT = 2         # a missing file, an unknown name, a malformed option ...: nothing was run
EXIT_CASSETTE_MISS = 3     # replay mode needed an LLM exchange that no cassette holds
EXIT_PENDING = 75          # manual mode stopped at a prompt that waits for an answer
EXIT_INTERRUPTED = 130     # Ctrl-C or SIGTERM; everything recorded so far is kept

EXIT_CODES_HELP = f"""\
exit codes:
  {EXIT_OK}    success
  {EXIT_CHECK_FAILED}    the command ran and its check failed (e.g. a replay that does not reproduce)
  {EXIT_BAD_INPUT}    bad input (missing or malformed files, unknown names or options); nothing was run
  {EXIT_CASSETTE_MISS}    replay mode needed an LLM exchange that no cassette holds
  {EXIT_PENDING}   manual mode is waiting for an answer (see `c2c llm pending`)
  {EXIT_INTERRUPTED}  interrupted; everything recorded so far is kept
Errors are printed as one line; `c2c --debug COMMAND ...` shows the traceback."""


class C2CError(Exception):
    """Bad input to c2c. The message says what was wrong and what to do."""

    exit_code = EXIT_BAD_INPUT

    def __str__(self) -> str:        # KeyError would quote its message; every kind prints it as given
        return str(self.args[0]) if self.args else ""


class UnknownName(C2CError, KeyError):
    """An environment, game, task, key or run that does not exist."""


class BadOption(C2CError, TypeError):
    """An option the function or environment does not have."""


class BadValue(C2CError, ValueError):
    """A value out of range or malformed (a negative seed, a JSON string that does not parse ...)."""


def require_int(name: str, value, least: int) -> None:
    """A :class:`BadValue` unless ``value`` is an int (not a bool) of at least ``least``."""
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise BadValue(f"{name} must be an integer of at least {least}, not {value!r}")


def one_line(error: BaseException) -> str:
    """``error``'s message on one line: its lines joined by "; ", or by a space after a full stop or colon."""
    text = ""
    for line in (line.strip() for line in str(error).splitlines()):
        if line:
            text += ("" if not text else " " if text.endswith((".", ":", ";")) else "; ") + line
    return text or type(error).__name__


def read_text(path, what: str = "file") -> str:
    """The UTF-8 text of ``path``, or a :class:`BadValue` / :class:`UnknownName` saying what is wrong."""
    from pathlib import Path
    p = Path(path)
    if not p.exists():
        raise UnknownName(f"no {what} at {p}")
    if p.is_dir():
        raise BadValue(f"{p} is a folder, not a {what}")
    try:
        return p.read_text(encoding="utf-8")
    except UnicodeDecodeError as e:
        raise BadValue(f"{p} is not UTF-8 text (byte {e.start}: {e.reason}); save the {what} as UTF-8") from None
    except OSError as e:
        raise BadValue(f"cannot read {p}: {e.strerror}") from None


def json_dict(text: str | None, what: str) -> dict:
    """``text`` parsed as a JSON object (``{}`` for None), or a :class:`BadValue` naming ``what``."""
    import json
    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise BadValue(f"{what} is not valid JSON ({e.msg} at character {e.pos}): {text!r}; "
                       'give a JSON object, e.g. \'{"variant": "heavy"}\'') from None
    if not isinstance(value, dict):
        raise BadValue(f"{what} must be a JSON object, not {type(value).__name__}: {text!r}")
    return value
