"""Where the batch engine's compiled code is kept, and who compiles it: once per machine.

numba keeps a ``cache=True`` function beside its source file, keyed by that file's path, so an
installed copy and a checkout of the same code would each compile the loop (about a minute of
one core). Here the compiled loop is kept in one directory per machine instead,
``$SA_RULES_CACHE/loop/KEY`` (default ``~/.cache/sa-rules``), where KEY hashes the text of every
module of this package with the numba and Python versions: every copy of the same code shares
it, and a change to any of them (not only to the loop's own file) compiles afresh.

One process compiles at a time (a lock file); one that finishes writes a ``ready`` mark.
``--engine auto`` runs on the batch engine only when the mark is there: otherwise that command
runs on the scalar engine, whose records are the same, while :func:`compile_in_background`
fills the cache for the next one. This module imports neither numba nor the loop.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
import importlib.metadata
import os
import subprocess
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent
NO_BACKGROUND = "SA_RULES_NO_BACKGROUND_COMPILE"
"""Set (to anything but empty) to keep ``--engine auto`` from starting a background compile."""


def cache_dir() -> Path:
    """The machine's cache: ``$SA_RULES_CACHE``, else ``~/.cache/sa-rules``."""
    return Path(os.environ.get("SA_RULES_CACHE") or Path.home() / ".cache" / "sa-rules")


def source_key() -> str:
    """16 hex digits of the sha256 of this package's sources, numba's version and Python's
    (hashed again only when a source's size or modification time changes: numba asks for the
    key once per compiled function)."""
    stats = [(p, p.stat()) for p in sorted(PACKAGE.glob("*.py"))]
    return _key(tuple((p, st.st_mtime_ns, st.st_size) for p, st in stats))


@functools.lru_cache(maxsize=8)
def _key(stamps: tuple[tuple[Path, int, int], ...]) -> str:
    digest = hashlib.sha256()
    for path, _, _ in stamps:
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(importlib.metadata.version("numba").encode())
    digest.update(sys.version.encode())
    return digest.hexdigest()[:16]


def loop_dir() -> Path:
    """Where this source's compiled loop lives."""
    return cache_dir() / "loop" / source_key()


def ready() -> bool:
    """The loop is compiled for this source: importing it loads it from the cache."""
    return (loop_dir() / "ready").exists()


def unwritable() -> str | None:
    """Why the cache directory cannot be written (it is not a directory, no permission…), or
    None when it can."""
    try:
        loop_dir().mkdir(parents=True, exist_ok=True)
        (loop_dir() / "lock").touch()
    except OSError as exc:
        return f"the cache directory {cache_dir()} cannot be written ({exc.strerror})"
    return None


@contextlib.contextmanager
def _locked(blocking: bool) -> Iterator[bool]:
    """Hold the compile lock; yields False (holding nothing) if not ``blocking`` and taken."""
    where = loop_dir()
    where.mkdir(parents=True, exist_ok=True)
    with open(where / "lock", "w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


@contextlib.contextmanager
def compiling() -> Iterator[None]:
    """Around the import of the loop: one process compiles it at a time (the others wait,
    then load it from the cache); the mark of :func:`ready` once it is done. Where the cache
    cannot be written, numba compiles in this process and keeps the loop where it can."""
    if unwritable():
        yield
        return
    with _locked(blocking=True):
        yield
        (loop_dir() / "ready").touch()


def compile_in_background(rule_files: Sequence[str] = (), low_priority: bool = True) -> bool:
    """Start a process that compiles the loop into the cache, and the kernels of the rule sets
    in ``rule_files``, unless one is compiling it now or ``$SA_RULES_NO_BACKGROUND_COMPILE``
    is set; True if one was started. At low priority (nice 19) it takes only the CPU the
    command that started it leaves idle, so that command runs as fast as it would on the
    scalar engine alone."""
    if os.environ.get(NO_BACKGROUND) or unwritable():
        return False
    with _locked(blocking=False) as free:
        if not free:
            return False
    nice = "os.nice(19); " if low_priority else ""
    log = open(cache_dir() / "loop" / f"{source_key()}.log", "w")
    subprocess.Popen(
        [sys.executable, "-c", f"import os; {nice}{_COMPILE}", *rule_files],
        stdin=subprocess.DEVNULL,
        stdout=log,
        stderr=log,
        # its own process group, so the Ctrl-C that ends this command does not end it; the same
        # session, so that nice applies (Linux schedules each session's group apart)
        process_group=0,
        cwd=PACKAGE.parents[1],  # this copy of sim, not another one on the path
    )
    log.close()
    return True


_COMPILE = (
    "import sys; from sim.batch import load; from sa_rules.rules import load_rules; "
    "load([load_rules(f) for f in sys.argv[1:]])"
)
"""The background process: the loop (sim.batch.load imports sim.batch.engine), then the kernels."""


class SharedLocator:
    """numba's cache locator for this package's functions: :func:`loop_dir`, the same for
    every copy of the same source; the stamp is that source's key, so a copy never meets
    another's stale code."""

    def __init__(self, py_func, py_file: str) -> None:
        self._py_file = py_file  # numba names it in a warning
        self._lineno = py_func.__code__.co_firstlineno
        self._path = str(loop_dir())

    def ensure_cache_path(self) -> None:
        os.makedirs(self._path, exist_ok=True)

    def get_cache_path(self) -> str:
        return self._path

    def get_source_stamp(self) -> str:
        return source_key()

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file: str) -> SharedLocator | None:
        if Path(py_file).resolve().parent != PACKAGE:
            return None  # a rule set's kernel, in the cache directory: numba's own locator
        locator = cls(py_func, py_file)
        try:
            locator.ensure_cache_path()
        except OSError:
            return None  # an unwritable cache: numba's own locators, as numba's do
        return locator


def install_locator() -> None:
    """Make numba look up this package's compiled functions through :class:`SharedLocator`
    (before any of them is decorated: :mod:`sim.batch.core` calls this first)."""
    from numba.core import caching

    impl = vars(caching).get("CacheImpl") or vars(caching)["_CacheImpl"]  # _: before 0.62
    if SharedLocator not in impl._locator_classes:
        impl._locator_classes.insert(0, SharedLocator)
