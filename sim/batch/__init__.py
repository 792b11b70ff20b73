"""The batch engine: a compiled per-trial loop whose records are the scalar engine's.

``run_trials(scenario, rules, seed, trials)`` returns exactly
``[sim.trial.run_trial(scenario, rules, seed, t) for t in trials]``, computed by numba-compiled
code (:mod:`sim.batch.loop`); ``supports(scenario, rules)`` says whether it can, so that a
caller falls back to the scalar engine per cell. numba is an optional extra, imported only when
a cell is run or checked, never at ``import sim``.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sa_rules.rules import RuleSet
from sim.scenario import Scenario

NEEDS_NUMBA = "the batch engine needs numba: pip install 'sa-rules[fast]'"


def installed() -> bool:
    """numba is installed (the batch engine's one extra dependency)."""
    return importlib.util.find_spec("numba") is not None


def ready() -> bool:
    """The loop is compiled for this source (:mod:`sim.batch.cache`): using it costs no compile."""
    from sim.batch.cache import ready as compiled

    return compiled()


_NOTICE: list[str] = []


def start_background_compile(rulesets: Sequence[RuleSet] = ()) -> None:
    """Start compiling the loop, and the kernels of ``rulesets``' files, in a background
    process for the next command (unless one is compiling, or it is switched off), and say so
    on stderr once per process."""
    if _NOTICE:
        return
    from sim.batch.cache import NO_BACKGROUND, compile_in_background, unwritable

    if (problem := unwritable()) is not None:
        _NOTICE.append(f"{problem}; this run uses the scalar engine, whose records are the same")
    elif compile_in_background([r.source for r in rulesets if Path(r.source).is_file()]):
        _NOTICE.append(
            "compiling the batch engine in the background (about a minute of one core); this run uses the scalar engine, whose records are the same"
        )
    elif os.environ.get(NO_BACKGROUND):
        _NOTICE.append(
            f"the batch engine is not compiled yet and {NO_BACKGROUND} is set; this run uses the scalar engine, whose records are the same"
        )
    else:
        _NOTICE.append(
            "the batch engine is being compiled by another process; this run uses the scalar engine, whose records are the same"
        )
    print(_NOTICE[0], file=sys.stderr)


def supports(scenario: Scenario, rules: RuleSet) -> str | None:
    """None if :func:`run_trials` can run the cell; else the reason, in one line."""
    if not installed():
        return NEEDS_NUMBA
    from sim.batch.layout import supports as layout_supports

    reason = layout_supports(scenario, rules)
    if reason is not None:
        return reason
    from sim.batch.core import hypot_matches

    if not hypot_matches():
        return "this Python's math.hypot differs from the batch engine's port of it"
    return None


def run_trials(
    scenario: Scenario, rules: RuleSet, seed: int, trials: list[int] | range
) -> list[dict[str, Any]]:
    """The records of ``trials`` (trial indices) of the cell with base ``seed``, equal to
    the scalar engine's; raises ValueError for a cell :func:`supports` refuses."""
    reason = supports(scenario, rules)
    if reason is not None:
        raise ValueError(reason)
    from sim.batch.engine import run_trials as run

    return run(scenario, rules, seed, trials)


def load(rulesets: list[RuleSet]) -> None:
    """Compile (the first time; later, load from the cache) the loop and these rule sets'
    kernels in this process: called before a pool's workers fork, so that they share them.
    If that takes more than two seconds (numba compiling the loop, once), says so on stderr."""
    notice = threading.Timer(
        2.0, print, ["compiling the batch engine, once …"], {"file": sys.stderr}
    )
    notice.start()
    try:
        from sim.batch.engine import kernel

        for rules in rulesets:
            kernel(rules)
    finally:
        notice.cancel()
        notice.join()  # no thread left when the workers fork


def run_one(scenario: Scenario, rules: RuleSet, seed: int, trial: int) -> dict[str, Any]:
    """One trial's record (``run_trial``'s), for a cell :func:`supports` accepts."""
    from sim.batch.engine import run_one as run

    return run(scenario, rules, seed, trial)
