"""Containment for untrusted programs at run time.

A check cannot prove that a program halts or stays small, so loaded programs
run in a forked child process with limits:

- time: an alarm in the child raises :class:`TimeUp` inside the running code
  at the deadline (and again every second after it); if the child still has
  not finished at the deadline plus a grace period (code that swallows the
  exception, or a long C-level computation such as a huge ``pow``), the
  parent kills it;
- memory: the child's address space is capped at its size at fork plus
  ``memory_mb``, so an allocation bomb meets ``MemoryError`` in the child;
- recursion: the child's recursion limit is set, so runaway recursion is a
  ``RecursionError`` like any other exception.

The child sends its result back as JSON (never pickle), so nothing the program
made can travel into the parent. Whatever happens, the parent gets an
:class:`Outcome` and goes on.
"""
from __future__ import annotations

import json
import os
import resource
import select
import signal
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable

DEFAULT_TIME_S = 60.0
DEFAULT_MEMORY_MB = 1024
DEFAULT_RECURSION = 2000
GRACE_S = 3.0


class TimeUp(BaseException):
    """Raised inside contained code when its time limit is reached.

    A ``BaseException`` so that a program's ``except Exception`` does not swallow it.
    """


@dataclass(frozen=True)
class Limits:
    time_s: float = DEFAULT_TIME_S
    memory_mb: int = DEFAULT_MEMORY_MB
    recursion: int = DEFAULT_RECURSION
    grace_s: float = GRACE_S       # after the alarm, how long before the parent kills the child


@dataclass
class Outcome:
    """What came back from a contained call.

    ``status`` is ``ok`` (``value`` holds the JSON result), ``error`` (the
    target raised: ``error`` says what), ``killed`` (the child overran its time
    and was killed) or ``crashed`` (the child died on its own: a signal or an
    unexpected exit).
    """

    status: str
    value: Any = None
    error: str | None = None
    elapsed_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _vm_bytes() -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _child(write_fd: int, target: Callable[..., Any], args: tuple, limits: Limits) -> None:
    """Runs in the forked child; never returns."""
    status = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        vm = _vm_bytes()
        if vm:
            cap = vm + limits.memory_mb * 1024 * 1024
            _, hard = resource.getrlimit(resource.RLIMIT_AS)
            if hard != resource.RLIM_INFINITY:
                cap = min(cap, hard)
            resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
        sys.setrecursionlimit(limits.recursion)

        def _alarm(signum, frame):
            raise TimeUp(f"time limit of {limits.time_s:g} s reached")

        signal.signal(signal.SIGALRM, _alarm)
        signal.setitimer(signal.ITIMER_REAL, limits.time_s, 1.0)
        try:
            payload = {"status": "ok", "value": target(*args)}
        except TimeUp as e:
            payload = {"status": "error", "error": f"TimeUp: {e}"}
        except MemoryError:
            payload = {"status": "error", "error": f"MemoryError: the memory limit of {limits.memory_mb} MB was reached"}
        except RecursionError as e:
            payload = {"status": "error", "error": f"RecursionError: {e}"}
        except Exception as e:  # the target's own failure, reported to the parent
            payload = {"status": "error", "error": f"{type(e).__name__}: {e}"}
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, signal.SIG_IGN)
        try:
            data = json.dumps(payload, allow_nan=True).encode("utf-8")
        except (TypeError, ValueError) as e:
            data = json.dumps({"status": "error", "error": f"result is not JSON: {e}"}).encode()
        view = memoryview(data)
        while view:
            n = os.write(write_fd, view)
            view = view[n:]
    except BaseException:
        status = 70
    finally:
        os._exit(status)


def run(target: Callable[..., Any], *args: Any, limits: Limits = Limits()) -> Outcome:
    """Call ``target(*args)`` in a forked child under ``limits``; its result must be JSON-able."""
    read_fd, write_fd = os.pipe()
    start = time.perf_counter()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # child
        os.close(read_fd)
        _child(write_fd, target, args, limits)
    os.close(write_fd)
    chunks: list[bytes] = []
    deadline = start + limits.time_s + limits.grace_s
    killed = False
    try:
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                os.kill(pid, signal.SIGKILL)
                killed = True
                break
            ready, _, _ = select.select([read_fd], [], [], min(left, 1.0))
            if ready:
                chunk = os.read(read_fd, 1 << 16)
                if not chunk:
                    break
                chunks.append(chunk)
    finally:
        os.close(read_fd)
        _, wait_status = os.waitpid(pid, 0)
    elapsed = time.perf_counter() - start
    if killed:
        return Outcome("killed", error=f"did not finish within its time limit of {limits.time_s:g} s "
                                       f"(+{limits.grace_s:g} s grace) and was killed", elapsed_s=elapsed)
    if not chunks:
        if os.WIFSIGNALED(wait_status):
            sig = signal.Signals(os.WTERMSIG(wait_status)).name
            why = f"the process died from {sig}"
        else:
            why = f"the process exited with status {os.WEXITSTATUS(wait_status)} and no result"
        return Outcome("crashed", error=why, elapsed_s=elapsed)
    payload = json.loads(b"".join(chunks))
    return Outcome(payload["status"], value=payload.get("value"), error=payload.get("error"),
                   elapsed_s=elapsed)


def _probe(source: str, entry: str, arity: int, sample_args: tuple | None):
    from c2c import program
    p = program.load(source, entry, arity)
    if sample_args is not None:
        p(*sample_args)
    return True


def load_contained(source: str, entry: str = "policy", arity: int | None = None,
                   sample_args: tuple | None = None, limits: Limits = Limits(time_s=10.0)):
    """Check and load ``source``, running its module code (and, if given, one call on
    ``sample_args``) in a contained child first; then load it here.

    Programs can touch nothing but their own namespace, so what loads cleanly
    in the child loads the same way here. Raises :class:`c2c.program.ProgramError`.
    """
    from c2c import program
    arity = arity if arity is not None else (2 if entry == "terms" else 1)
    program.check(source, entry, arity)
    outcome = run(_probe, source, entry, arity, sample_args, limits=limits)
    if not outcome.ok:
        raise program.ProgramError(f"the program failed when loaded and run once: {outcome.error}")
    return program.load(source, entry, arity)
