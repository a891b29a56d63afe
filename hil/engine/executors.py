"""Where chunks run: this machine's cores (``local``) or a Dask cluster (``dask``).

An :class:`Executor` has two ways in:

- :meth:`Executor.as_completed` ``(fn, items)`` yields ``(i, fn(items[i]))`` as each call
  returns (the sweep writes each chunk's rows the moment they arrive);
- :meth:`Executor.map` ``(fn, items)`` returns ``[fn(x) for x in items]`` in order: the
  map-like that scipy's ``differential_evolution(workers=...)`` takes (tools/tune.py).

``local`` (the default) runs a process pool of ``workers`` processes (default: every core;
1 runs in this process, no pool). ``dask`` connects to ``--scheduler tcp://HOST:PORT``, or
without one starts a :class:`distributed.LocalCluster` of ``workers`` single-threaded
worker processes on the loopback (no dashboard), so the path runs and is tested on one
machine. Dask reschedules the chunk of a worker that dies; a chunk whose result has
arrived is on disk and is never lost. Dask is optional (``pip install -e '.[cluster]'``);
nothing imports it unless ``dask`` is asked for.
"""

from __future__ import annotations

import abc
import functools
import importlib.util
import multiprocessing
import os
import signal
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from types import ModuleType
from typing import Any

from hil.errors import ConfigError

__all__ = ["EXECUTORS", "DaskExecutor", "Executor", "LocalExecutor", "make_executor"]

EXECUTORS = ("local", "dask")
DASK_MISSING = "--executor dask needs dask[distributed]: pip install -e '.[cluster]'"


def cores() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


class Executor(abc.ABC):
    """Runs calls of a picklable ``fn`` on picklable items, somewhere."""

    kind: str = ""
    workers: int = 1

    @abc.abstractmethod
    def as_completed(self, fn: Callable[[Any], Any], items: Sequence[Any]
                     ) -> Iterator[tuple[int, Any]]:
        """``(i, fn(items[i]))`` for every item, in the order they finish."""

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
        """``[fn(x) for x in items]``, computed by the workers."""
        items = list(items)
        out: list[Any] = [None] * len(items)
        for i, r in self.as_completed(fn, items):
            out[i] = r
        return out

    def __call__(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
        """The executor is itself a map-like (scipy's ``workers=`` calls it so)."""
        return self.map(fn, items)

    def close(self) -> None:  # noqa: B027 - a hook: executors without workers hold nothing
        """Release the workers (idempotent)."""

    def send_by_value(self, module: ModuleType) -> None:  # noqa: B027 - as close
        """Make ``module``'s functions and classes travel by value to the workers: for a
        module they cannot import (a script loaded by path, as tools/tune.py). Forked local
        workers inherit it; nothing to do here."""

    def describe(self) -> str:
        return f"{self.kind}, {self.workers} worker{'s' * (self.workers != 1)}"

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _worker_signals() -> None:
    """Pool workers leave Ctrl-C to the parent, which stops them (no tracebacks); SIGTERM
    (the pool's terminate) ends them at once, whatever handler the parent had set."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _indexed(fn: Callable[[Any], Any], item: tuple[int, Any]) -> tuple[int, Any]:
    return item[0], fn(item[1])


class LocalExecutor(Executor):
    """A process pool on this machine (``fork`` where there is one: the workers inherit
    what the parent imported, also a script's own module, as tools/tune.py's)."""

    kind = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = int(workers) if workers else cores()
        if self.workers < 1:
            raise ConfigError(f"--workers must be >= 1, got {workers!r}")
        self._pool: Any = None

    def _get_pool(self) -> Any:
        if self._pool is None:
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
            self._pool = ctx.Pool(self.workers, initializer=_worker_signals)
        return self._pool

    def as_completed(self, fn: Callable[[Any], Any], items: Sequence[Any]
                     ) -> Iterator[tuple[int, Any]]:
        if self.workers == 1 or len(items) <= 1:
            for i, x in enumerate(items):
                yield i, fn(x)
            return
        pool = self._get_pool()
        try:
            yield from pool.imap_unordered(functools.partial(_indexed, fn),
                                           list(enumerate(items)))
        except BaseException:
            self.terminate()
            raise

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
        items = list(items)
        if self.workers == 1 or len(items) <= 1:
            return [fn(x) for x in items]
        try:
            return list(self._get_pool().map(fn, items))
        except BaseException:
            self.terminate()
            raise

    def terminate(self) -> None:
        """Stop the workers now (an interrupt: their chunks are not needed any more)."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None


def _call_pickled(fn_blob: bytes, item: Any) -> Any:
    """On a Dask worker: the callable sent by :meth:`DaskExecutor.as_completed`, called."""
    import cloudpickle

    return cloudpickle.loads(fn_blob)(item)


class DaskExecutor(Executor):
    """Chunks as tasks of a Dask distributed cluster.

    Parameters
    ----------
    scheduler : ``tcp://HOST:PORT`` of a running scheduler, or None for a LocalCluster
    workers : LocalCluster size (default: every core); ignored with a scheduler
    retries : times a task that raised is tried again (a killed worker's task is
        rescheduled by the scheduler regardless)
    """

    kind = "dask"

    def __init__(self, scheduler: str | None = None, workers: int | None = None,
                 retries: int = 2) -> None:
        try:
            import distributed
        except ImportError:
            raise ConfigError(DASK_MISSING) from None
        self.scheduler = scheduler
        self.retries = retries
        self._cluster: Any = None
        if scheduler is None:
            n = int(workers) if workers else cores()
            if n < 1:
                raise ConfigError(f"--workers must be >= 1, got {workers!r}")
            # silence_logs: the cluster's own log (a heartbeat cut by the teardown) is noise
            # here; a task's error still reaches this client as its exception
            with warnings.catch_warnings():  # "port 8787 in use": another cluster's, fine
                warnings.simplefilter("ignore", UserWarning)
                self._cluster = distributed.LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                    scheduler_port=0, dashboard_address=None, silence_logs=50)
            self.client = distributed.Client(self._cluster)
        else:
            if not scheduler.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
                raise ConfigError(f"--scheduler must be an address like tcp://HOST:PORT, "
                                  f"got {scheduler!r}")
            try:
                self.client = distributed.Client(scheduler, timeout="20s")
            except OSError as exc:
                raise ConfigError(f"--scheduler {scheduler}: cannot connect: {exc}") from None
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    def send_by_value(self, module: ModuleType) -> None:
        if module.__name__ != "__main__":  # __main__ goes by value anyway
            import cloudpickle

            cloudpickle.register_pickle_by_value(module)

    def worker_pids(self) -> dict[str, int]:
        """Worker address -> process id (what a fault-tolerance test kills)."""
        return self.client.run(os.getpid)  # type: ignore[no-any-return]

    def as_completed(self, fn: Callable[[Any], Any], items: Sequence[Any]
                     ) -> Iterator[tuple[int, Any]]:
        import cloudpickle
        import distributed

        # cloudpickle all the way down: Dask pickles a task's callable by reference unless
        # its own module is registered by value, not what it wraps (scipy's wrapper around
        # tools/tune.py's objective)
        blob = cloudpickle.dumps(fn)
        futures = [self.client.submit(_call_pickled, blob, x, pure=False,
                                      retries=self.retries) for x in items]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut, result in distributed.as_completed(futures, with_results=True):
                yield index[fut.key], result
                fut.release()
        except BaseException:
            self.client.cancel(futures)
            raise

    def describe(self) -> str:
        where = self.scheduler or "LocalCluster on 127.0.0.1"
        return f"dask ({where}), {self.workers} worker{'s' * (self.workers != 1)}"

    def close(self) -> None:
        client, cluster = getattr(self, "client", None), self._cluster
        self._cluster = None
        if client is not None:
            client.close()
            self.client = None  # type: ignore[assignment]
        if cluster is not None:
            cluster.close()


def check_options(kind: str, *, scheduler: str | None = None,
                  workers: int | None = None) -> None:
    """Refuse ``--executor KIND [--scheduler URL] [--workers N]`` that cannot run, before
    anything starts (a dry run too): an unknown kind, a scheduler without dask, fewer than
    one worker, dask not installed."""
    if kind not in EXECUTORS:
        raise ConfigError(f"--executor must be one of {', '.join(EXECUTORS)}, got {kind!r}")
    if kind == "local" and scheduler is not None:
        raise ConfigError("--scheduler needs --executor dask")
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise ConfigError(f"--workers must be >= 1, got {workers!r}")
    if kind == "dask" and not _importable("distributed"):
        raise ConfigError(DASK_MISSING)


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # ValueError: sys.modules[module] is None (hidden)
        return False


def make_executor(kind: str = "local", *, scheduler: str | None = None,
                  workers: int | None = None) -> Executor:
    """The executor of ``--executor KIND [--scheduler URL] [--workers N]``."""
    check_options(kind, scheduler=scheduler, workers=workers)
    if kind == "local":
        return LocalExecutor(workers)
    return DaskExecutor(scheduler, workers)
