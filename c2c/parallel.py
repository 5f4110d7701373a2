"""Rollout executors: serial, a local process pool, or a Ray cluster.

An executor maps a module-level function over a list of argument tuples and
returns the results IN ORDER, so whatever is computed from them (a fitted W, a
refit's accepted constants) is identical for any executor and any number of
workers. Work is shipped as plain picklable arguments; each worker keeps its
own environments in :func:`worker_cache`.

Workers never run untrusted code themselves: a task that plays a program
(a feature map, a refitted controller) forks a fresh contained child for it
(:func:`c2c.sandbox.run`), whichever executor runs the task.
"""
from __future__ import annotations

import multiprocessing as mp
import os
from typing import Any, Callable, Iterable, Sequence

EXECUTORS = ("serial", "process", "ray")
_CACHE: dict[Any, Any] = {}


def worker_cache(key: Any, make: Callable[[], Any]) -> Any:
    """A per-process cache (an env per worker, say), filled on first use."""
    value = _CACHE.get(key)
    if value is None:
        value = _CACHE[key] = make()
    return value


def default_workers() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _star(args: tuple) -> Any:
    fn, a = args
    return fn(*a)


class SerialExecutor:
    kind, workers = "serial", 1

    def map(self, fn: Callable, items: Iterable[Sequence]) -> list:
        return [fn(*a) for a in items]

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _worker_signals() -> None:
    """A worker ends quietly on SIGTERM (``close`` terminates the pool), whatever handler it forked with.

    ``c2c`` turns SIGTERM into KeyboardInterrupt in its own process; a forked worker
    that kept that handler raised it inside its exit code when the pool was
    terminated, printed a traceback, and could leave ``close`` waiting on it forever.
    """
    import signal
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


class ProcessExecutor(SerialExecutor):
    """A pool of forked worker processes (the local default)."""

    kind = "process"

    def __init__(self, workers: int | None = None):
        import signal
        self.workers = workers or default_workers()
        # Fork the workers with SIGTERM at its default, so that one terminated before its
        # initializer ran still dies (with c2c's handler it could swallow the signal and
        # leave close() waiting forever); the initializer covers workers forked later.
        previous = signal.signal(signal.SIGTERM, signal.SIG_DFL)
        try:
            self._pool = mp.get_context("fork").Pool(self.workers, initializer=_worker_signals)
        finally:
            signal.signal(signal.SIGTERM, previous)

    def map(self, fn: Callable, items: Iterable[Sequence]) -> list:
        items = list(items)
        chunk = max(1, len(items) // (4 * self.workers))
        return self._pool.map(_star, [(fn, tuple(a)) for a in items], chunksize=chunk)

    def close(self) -> None:
        self._pool.terminate()
        self._pool.join()


class RayExecutor(SerialExecutor):
    """Tasks on a Ray cluster (``address`` as ``ray.init`` takes it; None starts a local one)."""

    kind = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None):
        try:
            import ray
        except ImportError as e:
            raise RuntimeError("the ray executor needs the `ray` extra: pip install -e '.[ray]'") from e
        if not ray.is_initialized():
            ray.init(address=address, num_cpus=workers if address is None else None,
                     include_dashboard=False, log_to_driver=False)
        self._ray = ray
        self._remote = ray.remote(_star)
        self.workers = int(ray.cluster_resources().get("CPU", 1))

    def map(self, fn: Callable, items: Iterable[Sequence]) -> list:
        refs = [self._remote.remote((fn, tuple(a))) for a in items]
        return self._ray.get(refs)


def make_executor(kind: str = "process", workers: int | None = None, address: str | None = None):
    if kind not in EXECUTORS:
        raise ValueError(f"unknown executor {kind!r}; use one of: {', '.join(EXECUTORS)}")
    if kind == "serial" or (kind == "process" and workers == 1):
        return SerialExecutor()
    if kind == "process":
        return ProcessExecutor(workers)
    return RayExecutor(address, workers)
