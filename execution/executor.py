"""Where independent tasks run: in this process, or on a Dask cluster.

One small seam for every parallel layer above the core (sweep chunks,
multi-start starts, Pareto points, yield batches). A task is a pure function
of picklable arguments; the same function gives the same result wherever it
runs, so a run on a cluster is identical to the in-process run (and a
journal of finished tasks, :class:`ggopt.execution.journal.TaskJournal`, lets
an interrupted run resume to the same result). docs/scale.md.

- ``scheduler=None`` (the default): in this process, in order, no Dask.
- ``"local"``: a ``dask.distributed.LocalCluster`` on this machine (one
  single-threaded worker process per core, or ``workers``).
- ``"tcp://HOST:PORT"`` (or ``tls://``, ``ucx://``, ``inproc://``): an
  existing Dask scheduler.

Dask is an optional extra (``pip install "ggopt[dask]"``) and is imported
only when a scheduler is asked for.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from ggopt.core.errors import GGoptError

__all__ = ["SchedulerError", "Executor", "InProcess", "DaskExecutor", "get_executor", "ordered"]

#: Seconds ``Client`` waits for a scheduler address to answer before a SchedulerError.
CONNECT_TIMEOUT = 10.0

_PROTOCOLS = ("tcp://", "tls://", "ucx://", "inproc://", "ws://", "wss://")


class SchedulerError(GGoptError, ValueError):
    """A scheduler that cannot be used: a malformed address, Dask missing, no cluster answering."""


def check_scheduler(scheduler: str | None) -> str | None:
    """Validate a scheduler name; returns it (``None`` for in-process). Raises SchedulerError."""
    if scheduler is None or scheduler in ("", "none", "in-process"):
        return None
    s = str(scheduler).strip()
    if s == "local" or s.startswith(_PROTOCOLS):
        return s
    raise SchedulerError(f"scheduler '{scheduler}': expected 'local' or a Dask scheduler address "
                         "such as tcp://HOST:8786")


class Executor:
    """Runs ``fn(item)`` for every item; subclasses say where.

    Attributes
    ----------
    workers : int
        How many tasks run at once (1 in-process).
    address : str or None
        The scheduler's address (None in-process).
    """

    workers = 1
    address: str | None = None

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any], *, name: str = "task",
                      window: int | None = None) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, fn(item))`` as tasks finish (in-process: in order).

        At most ``window`` tasks (default ``2 * workers``) are submitted and
        not yet collected, so results stream back and are never all held
        at once. An exception in a task is raised here.
        """
        raise NotImplementedError

    def map(self, fn, items, *, name: str = "task", window: int | None = None) -> Iterator[Any]:
        """Yield ``fn(item)`` in the order of ``items`` (a reorder buffer of at most ``window``)."""
        return ordered(self.map_unordered(fn, items, name=name, window=window))

    def close(self) -> None:
        """Release the cluster (a LocalCluster this executor started is shut down)."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class InProcess(Executor):
    """Every task in this process, one after the other, in order."""

    def map_unordered(self, fn, items, *, name: str = "task", window: int | None = None):
        for i, item in enumerate(items):
            yield i, fn(item)


class DaskExecutor(Executor):
    """Tasks on a ``dask.distributed`` cluster, submitted as pure tasks (identical tasks are computed once).

    Parameters
    ----------
    scheduler : str
        ``"local"`` or a scheduler address.
    workers : int, optional
        Worker processes of a ``"local"`` cluster (default: the number of cores).
    timeout : float, optional
        Seconds to wait for an address to answer (default :data:`CONNECT_TIMEOUT`).
    """

    def __init__(self, scheduler: str, workers: int | None = None, timeout: float | None = None):
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # the optional extra
            raise SchedulerError(f"scheduler '{scheduler}' needs Dask: pip install \"ggopt[dask]\" ({exc})") from None
        self._cluster = None
        if workers is not None and (isinstance(workers, bool) or not hasattr(workers, "__index__") or workers < 1):
            raise SchedulerError(f"workers {workers!r}: valid: an integer >= 1")
        try:
            if scheduler == "local":
                n = int(workers or os.cpu_count() or 1)
                with _workers_ignore_sigint():
                    self._cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                 dashboard_address=":0", silence_logs=40)
                self._client = Client(self._cluster)
            else:
                wait = CONNECT_TIMEOUT if timeout is None else timeout
                _probe(scheduler, wait)
                self._client = Client(scheduler, timeout=wait)
        except Exception as exc:  # nothing listening, a malformed host or port, a loop that did not start
            self.close()
            why = " ".join(str(exc).split()) or type(exc).__name__  # one line
            raise SchedulerError(f"scheduler '{scheduler}': cannot connect ({why}); valid: 'local' or the "
                                 "address of a running Dask scheduler, tcp://HOST:PORT") from None
        self.address = self._client.scheduler.address
        self.workers = max(1, sum(int(n) for n in self._client.nthreads().values()))

    @property
    def client(self):
        """The ``distributed.Client``."""
        return self._client

    def map_unordered(self, fn, items, *, name: str = "task", window: int | None = None):
        return self._stream(fn, items, name, window, in_order=False)

    def map(self, fn, items, *, name: str = "task", window: int | None = None):
        return self._stream(fn, items, name, window, in_order=True)

    def _stream(self, fn, items, name: str, window: int | None, in_order: bool):
        """Submit at most ``window`` items ahead of the last one handed out; yield as they finish.

        In order (``map``), a task's exception is raised when its item's turn
        comes (the first failing item's, as in-process), and the window also
        bounds the reorder buffer: item i is
        submitted only once item i - window has been yielded, so a slow task
        (or one resubmitted after a lost worker) stalls submission instead of
        letting finished results pile up. Identical items (the same key) are
        computed once while in flight.
        """
        from dask.base import tokenize
        from distributed import as_completed

        window = max(1, int(window or 2 * self.workers))
        it = iter(enumerate(items))
        flying: dict = {}  # key -> (future, [indices])
        done: dict[int, Any] = {}  # in order: finished results not yet yielded
        queue = as_completed()
        state = {"submitted": 0, "emitted": 0, "exhausted": False}

        def fill():
            while not state["exhausted"] and state["submitted"] - state["emitted"] < window:
                nxt = next(it, None)
                if nxt is None:
                    state["exhausted"] = True
                    return
                i, item = nxt
                key = f"{name}-{tokenize(fn, item)}"
                if key in flying:
                    flying[key][1].append(i)
                else:
                    fut = self._client.submit(fn, item, key=key, pure=True)
                    flying[key] = (fut, [i])
                    queue.add(fut)
                state["submitted"] += 1

        fill()
        for fut in queue:
            try:
                result = self._result(fut)  # a task's exception is raised here
            except SchedulerError:
                raise
            except Exception as exc:
                if not in_order:
                    raise
                result = _Raised(exc)  # in order, raised at its item's turn: the same error as in-process
            _, indices = flying.pop(fut.key)
            del fut
            for i in indices:
                if in_order:
                    done[i] = result
                else:
                    state["emitted"] += 1
                    yield i, result
            while in_order and state["emitted"] in done:
                state["emitted"] += 1
                value = done.pop(state["emitted"] - 1)
                if isinstance(value, _Raised):
                    raise value.exc
                yield value
            fill()

    def _result(self, fut):
        """``fut.result()``; a task given up after killing its workers is a SchedulerError."""
        from distributed import KilledWorker

        try:
            return fut.result()
        except KilledWorker as exc:
            why = " ".join(str(exc).split())[:300]
            raise SchedulerError(f"scheduler '{self.address}': a task was lost with its worker too many times "
                                 f"({why})") from None

    def close(self) -> None:
        client, cluster = getattr(self, "_client", None), self._cluster
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        self._client = self._cluster = None


class _Raised:
    """A task's exception held in the reorder buffer until its item's turn."""

    def __init__(self, exc: BaseException):
        self.exc = exc


def _probe(address: str, timeout: float) -> None:
    """A TCP address is checked with a plain socket first (OSError or ValueError where nothing
    answers or the port is malformed), so a failed connection never leaves a half-made Client
    (and its event-loop thread) behind in this process."""
    import socket

    if not address.startswith(("tcp://", "tls://")):
        return
    rest = address.split("://", 1)[1]
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"expected HOST:PORT, got '{rest}'")
    with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
        pass


class _workers_ignore_sigint:
    """While a LocalCluster starts its worker processes, SIGINT is ignored, and they inherit that.

    A Ctrl-C on a terminal goes to the whole process group. Without this, the workers die of it
    mid-task, each printing a traceback, while this process handles the interrupt (its
    journal, its one-line message). CPython installs its KeyboardInterrupt handler only where
    SIGINT is not ignored at start-up, so the workers leave it to this process, which closes
    the cluster. (Only possible in the main thread; elsewhere nothing changes.)
    """

    def __enter__(self):
        import signal

        try:
            self._saved = signal.signal(signal.SIGINT, signal.SIG_IGN)
        except ValueError:  # not the main thread
            self._saved = None
        return self

    def __exit__(self, *exc):
        import signal

        if self._saved is not None:
            signal.signal(signal.SIGINT, self._saved)


def get_executor(scheduler: str | None = None, workers: int | None = None) -> Executor:
    """The executor for ``scheduler`` (None: :class:`InProcess`). Use it as a context manager."""
    s = check_scheduler(scheduler)
    return InProcess() if s is None else DaskExecutor(s, workers)


def ordered(pairs: Iterable[tuple[int, Any]]) -> Iterator[Any]:
    """Put ``(index, value)`` pairs, indices 0..n-1 in any order, back in index order."""
    pending: dict[int, Any] = {}
    nxt = 0
    for i, value in pairs:
        pending[i] = value
        while nxt in pending:
            yield pending.pop(nxt)
            nxt += 1
