"""Running many independent tasks: in this process, on a local process pool, or on Dask.

Every campaign-like command (``trials``, ``stress``, ``tune``) hands its tasks to :func:`imap`,
which yields the results *in task order* whatever ran them, so a campaign's records do not
depend on where it ran. ``fn`` must be a module-level function (workers import it by name)
and each task is cheap to send (a few file paths and numbers), never a loaded object.
"""

from __future__ import annotations

import logging
import re
import signal
from collections import deque
from collections.abc import Callable, Generator, Iterable
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack
from typing import Any, TypeVar

from sa_rules.errors import SaRulesError

T = TypeVar("T")
R = TypeVar("R")


def imap(
    fn: Callable[[T], R], tasks: Iterable[T], workers: int = 1, *, dask: str | None = None
) -> Generator[R, None, None]:
    """``fn(task)`` for every task, yielded in task order, as soon as each is known.

    ``workers`` ≤ 1 runs in this process; more runs a process pool of that size (tasks are
    sent in chunks, so a pool costs microseconds per task, not milliseconds). ``dask`` runs
    on Dask instead: ``"local"`` starts a LocalCluster of ``workers`` processes here, an
    address ``tcp://HOST:PORT`` uses that scheduler's workers. A command that maps several
    times (tuning, a search in rounds) keeps one :class:`Workers` open instead.
    """
    with Workers(workers, dask) as w:
        yield from w.imap(fn, tasks)


class Workers:
    """Where a command's tasks run, from its first map to its last: this process, a process
    pool, or a Dask client (and the LocalCluster it started). Started on the first map, so a
    command that needs none pays for none; closed on exit, Ctrl-C included."""

    def __init__(self, workers: int = 1, dask: str | None = None) -> None:
        self.workers, self.address = workers, dask
        self.stack = ExitStack()
        self.pool: ProcessPoolExecutor | None = None
        self.client: Any = None

    def __enter__(self) -> Workers:
        return self

    def __exit__(self, kind, value, tb) -> None:
        if self.pool is not None:  # Ctrl-C: stop at once; else let the workers end in order
            self.pool.shutdown(wait=kind is None, cancel_futures=kind is not None)
        self.stack.close()

    def imap(self, fn: Callable[[T], R], tasks: Iterable[T]) -> Generator[R, None, None]:
        """``fn`` over ``tasks``, in task order (see :func:`imap`)."""
        tasks = list(tasks)
        if self.address is not None:
            yield from self._dask_imap(fn, tasks)
            return
        if self.workers <= 1 or len(tasks) <= 1:
            for task in tasks:
                yield fn(task)
            return
        if self.pool is None:
            self.pool = ProcessPoolExecutor(max_workers=self.workers, initializer=ignore_sigint)
        chunk = max(1, min(20, len(tasks) // (self.workers * 8) or 1))
        yield from self.pool.map(fn, tasks, chunksize=chunk)  # closed early: the rest cancelled

    def _connect(self) -> Any:
        address = self.address
        assert address is not None, "only a Dask pool connects"
        check_dask(address)
        import dask
        from distributed import Client, LocalCluster

        scheduler: Any = address
        if address == "local":
            # the workers' profiler samples every thread's stack each 10 ms: ~3 % of the trials
            with dask.config.set({"distributed.worker.profile.enabled": False}):
                cluster = LocalCluster(
                    n_workers=self.workers,
                    threads_per_worker=1,
                    dashboard_address="127.0.0.1:0",  # None would still serve HTTP on *:8787
                    silence_logs=logging.ERROR,
                    preload=[__name__],  # workers leave Ctrl-C to us: see dask_setup
                )
            scheduler = self.stack.enter_context(cluster)
        try:
            client = self.stack.enter_context(
                Client(scheduler, timeout=DASK_TIMEOUT_S, set_as_default=False)
            )
        except OSError:
            raise SaRulesError(
                f"cannot reach a Dask scheduler at {address} (waited {DASK_TIMEOUT_S} s)",
                field="--dask",
            ) from None
        try:
            client.wait_for_workers(1, timeout=DASK_TIMEOUT_S)
        except TimeoutError:
            raise SaRulesError(
                f"the Dask scheduler at {address} has no workers (waited {DASK_TIMEOUT_S} s)",
                field="--dask",
            ) from None
        return client

    def _dask_imap(self, fn: Callable[[T], R], tasks: list[T]) -> Generator[R, None, None]:
        """Chunks of tasks, a bounded window of chunks in flight, results in task order.

        Workers import ``fn`` by name, so remote workers need the same sa-rules installed (and
        the files the tasks name at the same paths). Closing the generator (Ctrl-C) cancels
        the chunks still queued.
        """
        if self.client is None:
            self.client = self._connect()
        if not tasks:
            return
        client = self.client
        threads = sum(client.nthreads().values())
        size = max(1, min(DASK_CHUNK, len(tasks) // (threads * DASK_WINDOW)))
        window: deque = deque()
        try:
            for start in range(0, len(tasks), size):
                chunk = tasks[start : start + size]
                window.append(client.submit(run_chunk, fn, chunk, pure=False))
                if len(window) >= threads * DASK_WINDOW:
                    yield from window.popleft().result()
            while window:
                yield from window.popleft().result()
        finally:  # Ctrl-C or a closed generator: drop the chunks still queued
            client.cancel(list(window))


def check_dask(address: str) -> None:
    """The checks ``--dask`` can make before any work: the extra is installed, and the
    address is ``local`` or ``tcp://HOST:PORT`` (reaching it comes with the first tasks)."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise SaRulesError(
            "needs the dask extra: pip install 'sa-rules[dask]'", field="--dask"
        ) from None
    if address != "local" and not _ADDRESS.fullmatch(address):
        raise SaRulesError(
            f"expected 'local' or a scheduler address tcp://HOST:PORT (got {address!r})",
            field="--dask",
        )


def ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which stops the pool and reports what was saved."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


DASK_CHUNK = 50  # tasks per Dask task at most: a Dask task costs milliseconds, a trial ~10 ms
DASK_WINDOW = 4  # chunks in flight per worker thread: no worker idles, memory stays flat
DASK_TIMEOUT_S = 10  # to reach the scheduler, and for a first worker to be there
_ADDRESS = re.compile(r"tcp://(\[[0-9a-fA-F:]+\]|[\w.-]+):\d{1,5}")


def dask_setup(worker: Any) -> None:
    """Run by each LocalCluster worker as it starts (Dask's preload hook, called by name)."""
    ignore_sigint()


def run_chunk(fn: Callable[[T], R], chunk: list[T]) -> list[R]:
    """One Dask task: ``fn`` over a chunk of tasks."""
    return [fn(task) for task in chunk]


def run_all(
    fn: Callable[[T], R],
    tasks: Iterable[T],
    workers: int = 1,
    on_result: Callable[[R], Any] | None = None,
    *,
    dask: str | None = None,
) -> list[R]:
    """:func:`imap` collected into a list, with ``on_result`` called on each result in order."""
    out = []
    results = imap(fn, tasks, workers, dask=dask)
    try:
        for r in results:
            out.append(r)
            if on_result is not None:
                on_result(r)
    finally:  # Ctrl-C inside on_result too: the pool stops now, not when collected
        results.close()
    return out
