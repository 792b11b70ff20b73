"""Running a cell's trials on the compiled loop (imports numba: reached only through
:func:`sim.batch.run_trials`)."""

from __future__ import annotations

from typing import Any

from sa_rules.rules import RuleSet
from sim.batch.kernels import kernel
from sim.batch.layout import BAILS, OK, Cell
from sim.batch.loop import run
from sim.scenario import Scenario
from sim.trial import run_trial


def run_trials(
    scenario: Scenario, rules: RuleSet, seed: int, trials: list[int] | range
) -> list[dict[str, Any]]:
    """The records of ``trials`` of the cell with base ``seed``."""
    return run_cell(scenario, rules, seed, trials)[0]


def run_cell(
    scenario: Scenario, rules: RuleSet, seed: int, trials: list[int] | range
) -> tuple[list[dict[str, Any]], list[tuple[int, str]]]:
    """The records of ``trials`` of the cell with base ``seed``, and the trials among them
    that the loop could not finish, which the scalar engine ran, each with the reason
    (:data:`sim.batch.layout.BAILS`)."""
    cell = Cell(scenario, rules)
    decide = kernel(rules)
    out, handed_back = [], []
    for t in trials:
        start = cell.start(seed, t)
        arrays = cell.outputs()
        x, y, th, wp = (a.copy() for a in start)
        status = run(
            decide, x, y, th, wp, cell.paths, cell.plen, cell.spec, cell.gains, cell.site,
            cell.zone, cell.boxes, cell.table, cell.slots, cell.n_ticks, *arrays.values(),
        )  # fmt: skip
        if status == OK:
            out.append(cell.record(seed, t, start, arrays))
        else:
            out.append(run_trial(scenario, rules, seed, t))
            handed_back.append((t, BAILS[status]))
    return out, handed_back
