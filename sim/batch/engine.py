"""Running a cell's trials on the compiled loop (imports numba: reached only through
:func:`sim.batch.run_trials`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from sa_rules.rules import RuleSet
from sim.batch.cache import compiling
from sim.batch.kernels import kernel
from sim.batch.layout import BAIL_PLAN, BAILS, NEED_PLAN, OK, Cell, Plans
from sim.scenario import Scenario
from sim.trial import run_trial

with compiling():  # importing this module is sim.batch.cache's background compile
    from sim.batch import loop

run: Callable[..., int] = loop.run
"""The compiled loop (a numba dispatcher, called with the arrays of its signature)."""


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
    cell, decide = Cell(scenario, rules), kernel(rules)
    out, handed_back = [], []
    for t in trials:
        record, bail, _ = _run(cell, decide, seed, t)
        out.append(record)
        if bail is not None:
            handed_back.append((t, bail))
    return out, handed_back


_CELLS: dict[tuple[int, int], tuple[Scenario, RuleSet, Cell]] = {}


def run_one(scenario: Scenario, rules: RuleSet, seed: int, trial: int) -> dict[str, Any]:
    """One trial's record, the cell's arrays built once per process (the campaign's jobs are
    single trials; the last few cells are kept)."""
    key = (id(scenario), id(rules))
    if key not in _CELLS:
        if len(_CELLS) >= 16:
            _CELLS.pop(next(iter(_CELLS)))
        _CELLS[key] = (scenario, rules, Cell(scenario, rules))  # the objects keep their ids
    return _run(_CELLS[key][2], kernel(rules), seed, trial)[0]


def run_traced(
    scenario: Scenario, rules: RuleSet, seed: int, trial: int
) -> tuple[dict[str, Any], np.ndarray | None]:
    """One trial's record and its every tick (rows of :data:`sim.batch.layout.T` per robot;
    None when the loop handed the trial back to the scalar engine): the safety fuzzer's
    view of the batch engine."""
    cell = Cell(scenario, rules)
    record, bail, arrays = _run(cell, kernel(rules), seed, trial, trace=True)
    return record, None if bail is not None else arrays["o_trace"][: record["ticks"]]


def _run(
    cell: Cell, decide, seed: int, t: int, trace: bool = False
) -> tuple[dict[str, Any], str | None, dict[str, np.ndarray]]:
    """Trial ``t`` on the loop, or on the scalar engine if the loop hands it back (and why),
    and the loop's arrays."""
    start = cell.start(seed, t)
    plans, request = Plans(cell), np.zeros(4)
    while True:  # once, and again from the start for each detour the loop asks for
        arrays = cell.outputs(trace)
        x, y, th, wp = (a.copy() for a in start)
        paths, plen = (
            (cell.paths.copy(), cell.plen.copy()) if cell.may_plan else (cell.paths, cell.plen)
        )
        status = run(
            decide, x, y, th, wp, paths, plen, cell.spec, cell.gains, cell.site, cell.zone,
            cell.boxes, cell.zones, cell.zmeta, cell.waits, cell.table, cell.slots, cell.n_ticks, *arrays.values(), *plans.arrays(),
            request,
        )  # fmt: skip
        if status != NEED_PLAN:
            break
        if not plans.add(request):
            status = BAIL_PLAN
            break
    if status == OK:
        return cell.record(seed, t, start, arrays), None, arrays
    return run_trial(cell.scenario, cell.rules, seed, t), BAILS[status], arrays
