"""Running many independent tasks: in this process, on a local process pool, or on Dask.

Every campaign-like command (``trials``, ``stress``, ``tune``) hands its tasks to :func:`imap`,
which yields the results *in task order* whatever ran them, so a campaign's records do not
depend on where it ran. ``fn`` must be a module-level function (workers import it by name)
and each task is cheap to send (a few file paths and numbers), never a loaded object.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


def imap(
    fn: Callable[[T], R], tasks: Iterable[T], workers: int = 1, *, dask: str | None = None
) -> Iterator[R]:
    """``fn(task)`` for every task, yielded in task order, as soon as each is known.

    ``workers`` ≤ 1 runs in this process; more runs a process pool of that size (tasks are
    sent in chunks, so a pool costs microseconds per task, not milliseconds).
    """
    tasks = list(tasks)
    if dask is not None:
        raise NotImplementedError("the Dask backend is not built yet")
    if workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            yield fn(task)
        return
    chunk = max(1, min(20, len(tasks) // (workers * 8) or 1))
    pool = ProcessPoolExecutor(max_workers=workers, initializer=ignore_sigint)
    try:
        yield from pool.map(fn, tasks, chunksize=chunk)
    except BaseException:  # Ctrl-C or a closed generator: stop at once
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which stops the pool and reports what was saved."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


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
