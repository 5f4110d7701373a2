"""The contained runner: the one place where LLM-written code runs.

Every untrusted program (a policy, a feature map, a refitted variant) runs
only inside a child process made by :func:`run`; the host, the pool workers
and the notebooks never execute it. A child is forked fresh for every call, so
nothing one program does (patching a class, mutating a module) can reach
another program's episodes, and it sends back only JSON (never pickle).

Layers, from the operating system inwards (:func:`layers` says which are on
here; a layer that cannot be had is reported with a warning, never skipped
silently):

- its own process group, killed as a whole when the call ends; the kernel
  kills the child if the process that made it dies (``PR_SET_PDEATHSIG``);
- a new, empty network namespace (no interface but a down loopback);
- started as root: dropped to ``nobody`` with no supplementary groups, and
  ``PR_SET_NO_NEW_PRIVS``; no new processes or threads (``RLIMIT_NPROC`` 0);
- no file writes (``RLIMIT_FSIZE`` 0), working folder a private scratch
  folder that is removed afterwards; every inherited descriptor closed but the
  result channel, standard input and output on ``/dev/null``;
- memory (the address space at fork plus ``memory_mb``), recursion depth,
  no core dumps;
- time: a ticker in the child raises :class:`TimeUp` at the call's deadline and
  :class:`DecisionTimeUp` in a decision that runs longer than ``decision_s``
  (see :data:`WATCH`); the parent kills the whole group at the deadline plus a
  grace period (code that swallows the exception, or a long C-level
  computation), or when the result grows past ``output_bytes``;
- interrupts: SIGINT or SIGTERM to the host ends the running child at once
  (:func:`run` kills it before it re-raises), and no child outlives the host.

Importing this module needs only the standard library.
"""
from __future__ import annotations

import ctypes
import json
import os
import resource
import select
import shutil
import signal
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable

DEFAULT_TIME_S = 60.0
DEFAULT_MEMORY_MB = 1024
DEFAULT_RECURSION = 2000
DECISION_S = 2.0                 # one decision longer than this ends its episode (a protocol constant)
GRACE_S = 3.0
OUTPUT_BYTES = 64 << 20          # the largest result a child may send back
TICK_S = 0.25                    # how often the child's watchdog looks at the clock
NOBODY = 65534

_CLONE_NEWNET = 0x40000000
_CLONE_NEWUSER = 0x10000000
_PR_SET_PDEATHSIG = 1
_PR_SET_NO_NEW_PRIVS = 38


class TimeUp(BaseException):
    """Raised inside contained code when its time limit is reached.

    A ``BaseException`` so that a program's ``except Exception`` does not swallow it.
    """


class DecisionTimeUp(TimeUp):
    """Raised inside a decision that has run longer than ``Limits.decision_s``."""


class ContainmentWarning(UserWarning):
    """An isolation layer is not available on this machine; the others still hold."""


@dataclass(frozen=True)
class Limits:
    time_s: float = DEFAULT_TIME_S
    memory_mb: int = DEFAULT_MEMORY_MB
    recursion: int = DEFAULT_RECURSION
    grace_s: float = GRACE_S       # after the deadline, how long before the parent kills the child
    decision_s: float = DECISION_S
    output_bytes: int = OUTPUT_BYTES

    @classmethod
    def for_cap(cls, cap: int | None, **kw: Any) -> "Limits":
        """The limits of one episode of at most ``cap`` decisions: 30 s plus 5 ms a decision."""
        return cls(time_s=30.0 + 0.005 * (cap or 20000), **kw)


@dataclass
class Outcome:
    """What came back from a contained call.

    ``status`` is ``ok`` (``value`` holds the JSON result), ``error`` (the
    target raised: ``error`` says what), ``killed`` (the child overran its time
    or its output limit and was killed) or ``crashed`` (the child died on its
    own: a signal or an unexpected exit).
    """

    status: str
    value: Any = None
    error: str | None = None
    elapsed_s: float = 0.0
    layers: dict | None = None     # each isolation layer: "on", or "off: why"

    @property
    def ok(self) -> bool:
        return self.status == "ok"


# ----------------------------------------------------------------------------- inside the child

class Watch:
    """The child's clock: ``since`` is set while a decision runs (0.0 otherwise)."""

    __slots__ = ("since", "deadline", "decision_s", "time_s")

    def __init__(self):
        self.since = 0.0
        self.deadline = float("inf")
        self.decision_s = DECISION_S
        self.time_s = DEFAULT_TIME_S


WATCH = Watch()                   # the episode runner marks decisions here (rollout.play_episode)
_INSIDE = False


def inside() -> bool:
    """True only in a contained child made by :func:`run`."""
    return _INSIDE


def _tick(signum, frame):
    now = time.monotonic()
    if now >= WATCH.deadline:
        raise TimeUp(f"time limit of {WATCH.time_s:g} s reached")
    since = WATCH.since
    if since and now - since > WATCH.decision_s:
        WATCH.since = 0.0
        raise DecisionTimeUp(f"one decision ran longer than {WATCH.decision_s:g} s")


def _libc():
    try:
        return ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None


def _vm_bytes() -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _isolate(keep_fd: int, limits: Limits, scratch: str) -> dict[str, str]:
    """Apply every layer to this (child) process; say which are on ("on") and which not (why)."""
    state: dict[str, str] = {}
    libc = _libc()

    def attempt(name: str, fn: Callable[[], None]) -> None:
        try:
            fn()
            state[name] = "on"
        except Exception as e:  # a layer this machine does not offer: reported, never silent
            state[name] = f"off: {type(e).__name__}: {e}"

    def call(fn_name: str, *args: int) -> None:
        if libc is None:
            raise OSError("libc is not loadable through ctypes")
        if getattr(libc, fn_name)(*args) != 0:
            err = ctypes.get_errno()
            raise OSError(err, os.strerror(err))

    parent = os.getppid()

    def deathsig():
        call("prctl", _PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        if os.getppid() != parent:       # the parent died before the call above: go now
            os._exit(75)

    def network():
        try:
            call("unshare", _CLONE_NEWNET)
        except OSError:
            if os.geteuid() == 0:
                raise
            call("unshare", _CLONE_NEWUSER | _CLONE_NEWNET)   # unprivileged: through a user namespace

    def descriptors():
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        os.close(null)
        os.closerange(3, keep_fd)
        os.closerange(keep_fd + 1, resource.getrlimit(resource.RLIMIT_NOFILE)[0])

    def privileges():
        if os.geteuid() != 0:
            raise PermissionError("not started as root: runs as the invoking user")
        os.setgroups([])
        os.setresgid(NOBODY, NOBODY, NOBODY)
        os.setresuid(NOBODY, NOBODY, NOBODY)

    def files():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)          # a write fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))
        os.chdir(scratch)

    def memory():
        vm = _vm_bytes()
        if not vm:
            raise OSError("/proc/self/status has no VmSize")
        cap = vm + limits.memory_mb * 1024 * 1024
        _, hard = resource.getrlimit(resource.RLIMIT_AS)
        if hard != resource.RLIM_INFINITY:
            cap = min(cap, hard)
        resource.setrlimit(resource.RLIMIT_AS, (cap, hard))

    attempt("process group", lambda: os.setpgid(0, 0))
    attempt("network namespace", network)
    attempt("closed descriptors", descriptors)
    attempt("scratch folder, no file writes", files)
    attempt("no privileges (nobody)", privileges)
    attempt("dies with its parent", deathsig)      # after the uid change, which clears it
    attempt("no new privileges", lambda: call("prctl", _PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0))
    attempt("no new processes", lambda: resource.setrlimit(resource.RLIMIT_NPROC, (0, 0)))
    attempt("no core dumps", lambda: resource.setrlimit(resource.RLIMIT_CORE, (0, 0)))
    attempt("memory", memory)
    sys.setrecursionlimit(limits.recursion)
    return state


def _child(write_fd: int, target: Callable[..., Any], args: tuple, limits: Limits, scratch: str) -> None:
    """Runs in the forked child; never returns."""
    global _INSIDE
    status = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)       # the host handles Ctrl-C, then kills us
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        layers = _isolate(write_fd, limits, scratch)
        _INSIDE = True
        WATCH.time_s, WATCH.decision_s = limits.time_s, limits.decision_s
        WATCH.deadline = time.monotonic() + limits.time_s
        signal.signal(signal.SIGALRM, _tick)
        signal.setitimer(signal.ITIMER_REAL, min(TICK_S, limits.time_s), TICK_S)
        try:
            payload = {"status": "ok", "value": target(*args)}
        except TimeUp as e:
            payload = {"status": "error", "error": f"TimeUp: {e}"}
        except MemoryError:
            payload = {"status": "error", "error": f"MemoryError: the memory limit of {limits.memory_mb} MB was reached"}
        except RecursionError as e:
            payload = {"status": "error", "error": f"RecursionError: {e}"}
        except Exception as e:  # the target's own failure, reported to the parent
            payload = {"status": "error", "error": describe(e)}
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, signal.SIG_IGN)
        payload["layers"] = layers
        try:
            data = json.dumps(payload, allow_nan=True).encode("utf-8")
        except (TypeError, ValueError) as e:
            data = json.dumps({"status": "error", "error": f"result is not JSON: {e}", "layers": layers}).encode()
        view = memoryview(data)
        while view:
            n = os.write(write_fd, view)
            view = view[n:]
    except BaseException:
        status = 70
    finally:
        os._exit(status)


MESSAGE_CHARS = 500               # the longest error message kept (the rest is cut, saying so)


def describe(e: BaseException, limit: int = MESSAGE_CHARS) -> str:
    """``Type: message`` of an exception a program raised, bounded, whatever its ``__str__`` does."""
    return bound(f"{type(e).__name__}: {message_of(e)}", limit)


def message_of(e: BaseException) -> str:
    """``str(e)``, or a stand-in when the program's exception cannot be printed."""
    try:
        return str(e)
    except TimeUp:
        raise
    except BaseException:  # noqa: BLE001  (a hostile __str__ may raise anything)
        return "<the error message could not be printed>"


def bound(text: str, limit: int = MESSAGE_CHARS) -> str:
    """``text`` cut to ``limit`` characters, saying how much was left out."""
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... [{len(text) - limit:,} more characters cut]"


# ----------------------------------------------------------------------------- the parent's side

_LIVE: set[int] = set()            # process groups of running children (killed if the host exits)
_WARNED: set[str] = set()


def _kill_group(pid: int) -> None:
    for kill in (os.killpg, os.kill):
        try:
            kill(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def kill_all() -> None:
    """Kill every running child of this process (an interrupt handler or exit hook calls this)."""
    for pid in list(_LIVE):
        _kill_group(pid)


def _warn(layers: dict[str, str]) -> None:
    for name, state in layers.items():
        if state != "on" and name not in _WARNED:
            _WARNED.add(name)
            warnings.warn(f"containment layer {name!r} is not available here ({state[5:]}); "
                          "the other layers still hold (see `c2c doctor`)", ContainmentWarning, stacklevel=3)


def run(target: Callable[..., Any], *args: Any, limits: Limits = Limits()) -> Outcome:
    """Call ``target(*args)`` in a fresh contained child under ``limits``; its result must be JSON-able.

    ``target`` is trusted c2c code that loads the untrusted program itself
    (with :func:`c2c.program.load`, which works only in such a child). The
    arguments reach the child through the fork, not through serialization.
    """
    from c2c import program, schema  # noqa: F401  (imported here, once: a child cannot import after dropping privileges)
    scratch = tempfile.mkdtemp(prefix="c2c-sandbox-")
    if os.geteuid() == 0:
        os.chown(scratch, NOBODY, NOBODY)
    read_fd, write_fd = os.pipe()
    start = time.perf_counter()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # child
        os.close(read_fd)
        _child(write_fd, target, args, limits, scratch)
    _LIVE.add(pid)
    try:
        os.setpgid(pid, pid)      # also done by the child: whichever runs first
    except OSError:
        pass
    os.close(write_fd)
    chunks: list[bytes] = []
    size = 0
    deadline = start + limits.time_s + limits.grace_s
    why_killed = None
    reaped = False
    try:
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                why_killed = (f"did not finish within its time limit of {limits.time_s:g} s "
                              f"(+{limits.grace_s:g} s grace) and was killed")
                break
            ready, _, _ = select.select([read_fd], [], [], min(left, 1.0))
            if ready:
                chunk = os.read(read_fd, 1 << 16)
                if not chunk:
                    break
                chunks.append(chunk)
                size += len(chunk)
                if size > limits.output_bytes:
                    why_killed = f"sent back more than {limits.output_bytes:,} bytes and was killed"
                    break
        _kill_group(pid)          # whatever it left running in its group goes too
        _, wait_status = os.waitpid(pid, 0)
        reaped = True
    finally:
        os.close(read_fd)
        if not reaped:            # an interrupt (or any error) in the parent: the child goes now
            _kill_group(pid)
            os.waitpid(pid, 0)
        _LIVE.discard(pid)
        shutil.rmtree(scratch, ignore_errors=True)
    elapsed = time.perf_counter() - start
    if why_killed:
        return Outcome("killed", error=why_killed, elapsed_s=elapsed)
    if not chunks:
        if os.WIFSIGNALED(wait_status):
            why = f"the process died from {signal.Signals(os.WTERMSIG(wait_status)).name}"
        else:
            why = f"the process exited with status {os.WEXITSTATUS(wait_status)} and no result"
        return Outcome("crashed", error=why, elapsed_s=elapsed)
    try:
        payload = json.loads(b"".join(chunks))
    except ValueError as e:
        return Outcome("crashed", error=f"the process sent back a broken result ({e})", elapsed_s=elapsed)
    _warn(payload.get("layers", {}))
    return Outcome(payload["status"], value=payload.get("value"), error=payload.get("error"), elapsed_s=elapsed,
                   layers=payload.get("layers"))


# ----------------------------------------------------------------------------- checked programs


def _trial(source: str, entry: str, arity: int, sample_args: tuple | None):
    from c2c import program
    p = program.load(source, entry, arity)
    if sample_args is not None:
        p(*sample_args)
    return True


def trial(source: str, entry: str = "policy", arity: int | None = None, sample_args: tuple | None = None,
          limits: Limits = Limits(time_s=10.0)) -> str:
    """Check ``source``, then run its module code (and, if given, one call on ``sample_args``)
    in a contained child. Returns ``source``; raises :class:`c2c.program.ProgramError`.

    Nothing is loaded here: the program only ever runs in contained children.
    """
    from c2c import program
    arity = arity if arity is not None else (2 if entry == "terms" else 1)
    program.check(source, entry, arity)
    outcome = run(_trial, source, entry, arity, sample_args, limits=limits)
    if not outcome.ok:
        raise program.ProgramError(f"the program failed when loaded and run once: {outcome.error}")
    return source


def _probe_layers() -> dict:
    """Runs in a child: what an untrusted program would meet here."""
    import socket  # trusted probe code, not a program: it may import what it likes
    out = {"uid": os.getuid(), "cwd": os.getcwd()}
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.5)
            s.connect(("1.1.1.1", 53))
        out["network"] = "reachable"
    except OSError as e:
        out["network"] = f"unreachable ({e.strerror or e})"
    try:
        pid = os.fork()
        if pid == 0:
            os._exit(0)
        os.waitpid(pid, 0)
        out["fork"] = "allowed"
    except OSError as e:
        out["fork"] = f"refused ({e.strerror})"
    try:
        with open("probe.txt", "w") as f:
            f.write("x")
            f.flush()
        out["write"] = "allowed"
    except OSError as e:
        out["write"] = f"refused ({e.strerror})"
    out["open_descriptors"] = sorted(int(fd) for fd in os.listdir("/proc/self/fd"))
    return out


def layers() -> dict:
    """Which layers are on here, and what a probe child meets under them (for ``c2c doctor``)."""
    import socket  # noqa: F401  (for the probe: imported before the child drops its privileges)
    probe = run(_probe_layers, limits=Limits(time_s=10.0))
    return {"layers": probe.layers or {}, "probe": probe.value if probe.ok else {"error": probe.error}}
