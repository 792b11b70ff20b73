"""Running a cell's trials on the compiled loop (imports numba: reached only through
:func:`sim.batch.run_trials`)."""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from sa_rules.rules import RuleSet
from sim.batch.core import hypot
from sim.batch.kernels import compiled
from sim.batch.layout import OK, Cell
from sim.scenario import Scenario
from sim.trial import run_trial


def run_trials(
    scenario: Scenario, rules: RuleSet, seed: int, trials: list[int] | range
) -> list[dict[str, Any]]:
    """The records of ``trials`` of the cell with base ``seed``; a trial the loop cannot
    finish (status BAIL) is run by the scalar engine."""
    cell = Cell(scenario, rules)
    run = compiled(rules).run
    out = []
    for t in trials:
        start = cell.start(seed, t)
        arrays = cell.outputs()
        x, y, th, wp = (a.copy() for a in start)
        status = run(
            x, y, th, wp, cell.paths, cell.plen, cell.spec, cell.gains, cell.site, cell.zone,
            cell.boxes, cell.table, cell.slots, cell.n_ticks, *arrays.values(),
        )  # fmt: skip
        if status == OK:
            out.append(cell.record(seed, t, start, arrays))
        else:
            out.append(run_trial(scenario, rules, seed, t))
    return out


@lru_cache(maxsize=1)
def hypot_matches() -> bool:
    """Whether the compiled port of ``math.hypot`` gives this interpreter's bits (it follows
    CPython 3.11's algorithm, which other versions may change) on a fixed sample."""
    rng = np.random.default_rng(13)
    for scale in (1e-3, 1.0, 1e3):
        for a, b in rng.uniform(-scale, scale, size=(2000, 2)):
            if hypot(a, b) != math.hypot(a, b):
                return False
    return True
