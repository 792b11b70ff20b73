"""Shared pytest configuration: hypothesis profiles and the import path of tests/strategies.py.

``CI=true pytest`` loads the "ci" profile (derandomized, so a CI run is reproducible, 100
examples, no deadline); otherwise the "dev" profile (hypothesis' defaults, no deadline: the
first call of a cached rollout or a pydantic model can be slow on a loaded machine).

The batch engine's loop is compiled once per machine (:mod:`sim.batch.cache`). Where it is not
yet, the session starts compiling it in a background process at once, and the tests marked
``batch`` (those that run the loop) run last, by which time it is done or nearly: they wait
for it rather than compile it again. Until then ``--engine auto`` runs on the scalar engine,
whose records are the same.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from hypothesis import settings

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:  # `from strategies import ...` whatever the import mode
    sys.path.insert(0, _HERE)

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=100)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "batch: runs the batch engine's compiled loop (run last)")


def pytest_sessionstart(session: pytest.Session) -> None:
    """Start compiling the loop in the background, once per machine (not in xdist's workers)."""
    if hasattr(session.config, "workerinput"):
        return
    from sim import batch

    if batch.installed():
        from sim.batch.cache import compile_in_background, ready

        if not ready():
            shipped = sorted(str(f) for f in (Path(__file__).parents[1] / "rules").glob("*.yaml"))
            compile_in_background(shipped, low_priority=False)  # a fair share beside the workers


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests that run the loop go last, in their order (see the module docstring)."""
    items.sort(key=lambda item: item.get_closest_marker("batch") is not None)
