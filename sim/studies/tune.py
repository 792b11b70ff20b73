"""Tuning a rule set's numbers over many layouts, with Optuna's ask/tell.

The objective of a candidate is its *pass rate* on the training layouts the oracle solves
(every robot arrives, no zone conflict, no safety stop), less a thousandth of its median
efficiency (time over the oracle's one-at-a-time time), so that among rule sets that pass
equally often the faster wins and a tie-break never outweighs one more layout passed. The
study asks for a fixed-size batch of candidates at a time, evaluates the batch (in parallel
when asked) and tells every value back in order; with a seeded sampler and deterministic
trials, the same command finds the same best numbers. The rule set's own numbers are the
first candidate, so tuning cannot end worse than where it started on the training set.
"""

from __future__ import annotations

import copy
import hashlib
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from functools import cache
from typing import Any, TypedDict

import yaml

from sa_rules.errors import SaRulesError
from sa_rules.rules import RuleSet, parse_rules
from sim.scenario import Scenario
from sim.studies.campaign import cell_engine
from sim.studies.oracle import solve
from sim.studies.stress import category
from sim.trial import run_trial

BATCH = 8
"""Candidates asked and told together (fixed, so a run does not depend on the worker count)."""


@dataclass(frozen=True)
class Param:
    path: tuple[str, ...]
    lo: float
    hi: float
    integer: bool

    @property
    def name(self) -> str:
        return ".".join(self.path)


def parse_params(texts: Iterable[str], doc: dict[str, Any]) -> list[Param]:
    """``priority.weights.alpha=0:20`` → a Param, checked against the rule file's content."""
    out = []
    for text in texts:
        m = re.fullmatch(r"\s*([A-Za-z0-9_.]+)\s*=\s*(-?[\d.eE+-]+)\s*:\s*(-?[\d.eE+-]+)\s*", text)
        if not m:
            raise SaRulesError(
                f"expected PATH=LOW:HIGH, e.g. priority.weights.alpha=0:20 (got '{text}')",
                field="--param",
            )
        path = tuple(m.group(1).split("."))
        try:
            lo, hi = float(m.group(2)), float(m.group(3))
        except ValueError:
            raise SaRulesError(
                f"LOW and HIGH must be numbers (got '{text}')", field="--param"
            ) from None
        if not lo < hi:
            raise SaRulesError(f"LOW must be below HIGH (got '{text}')", field="--param")
        value = _get(doc, path)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            where = "is not in the rule file" if value is None else f"is {value!r}, not a number"
            raise SaRulesError(f"'{m.group(1)}' {where}", field="--param")
        out.append(
            Param(path, lo, hi, isinstance(value, int) and lo.is_integer() and hi.is_integer())
        )
    if len({p.path for p in out}) != len(out):
        raise SaRulesError("names the same number twice", field="--param")
    return out


def _get(doc: Any, path: tuple[str, ...]) -> Any:
    for key in path:
        if not isinstance(doc, dict) or key not in doc:
            return None
        doc = doc[key]
    return doc


def with_values(
    doc: dict[str, Any], values: dict[str, float], params: list[Param]
) -> dict[str, Any]:
    out = copy.deepcopy(doc)
    for p in params:
        node = out
        for key in p.path[:-1]:
            node = node[key]
        v = values[p.name]
        node[p.path[-1]] = int(v) if p.integer else round(float(v), 6)
    return out


def dump_rules(doc: dict[str, Any], header: str = "") -> str:
    return header + yaml.safe_dump(doc, sort_keys=False, width=100, allow_unicode=True)


@cache
def _ruleset(text: str) -> RuleSet:
    return parse_rules(text, f"<candidate {hashlib.sha256(text.encode()).hexdigest()[:8]}>")


@dataclass(frozen=True)
class Layout:
    """A training or validation layout: a family sample or a scenario file, and its oracle."""

    family: str | None
    seed: int
    index: int
    scenario: str | None = None
    oracle_time_s: float | None = None


@cache
def _scenario(layout: Layout) -> Scenario:
    from sim.scenario import load_scenario
    from sim.studies.campaign import load_once
    from sim.studies.families import load_family

    if layout.scenario is not None:
        return load_scenario(layout.scenario)
    assert layout.family is not None, "a layout is a family sample or a scenario file"
    return load_once(layout.family, load_family).sample(layout.seed, layout.index).scenario


def solvable_layouts(layouts: list[Layout], imap: Callable) -> list[Layout]:
    """The layouts the oracle solves, each with its time (the others count for no one)."""
    out = []
    for layout, verdict in zip(layouts, imap(_oracle, layouts), strict=True):
        if verdict[0]:
            out.append(
                Layout(layout.family, layout.seed, layout.index, layout.scenario, verdict[1])
            )
    return out


def _oracle(layout: Layout) -> tuple[bool, float | None]:
    v = solve(_scenario(layout))
    return v.solvable, v.time_s


def _evaluate(job: tuple[str, Layout, int, str]) -> tuple[bool, float | None]:
    """(passed, efficiency) of one rule text on one layout and trial, on the engine given
    (batch or scalar, as sim.studies.campaign.resolve_engine gives it: the same record either way)."""
    text, layout, trial, engine = job
    scenario, rules = _scenario(layout), _ruleset(text)
    run: Callable[[Scenario, RuleSet, int, int], dict[str, Any]] = run_trial
    if cell_engine(engine, scenario, rules) == "batch":
        from sim.batch import run_one as run
    rec = run(scenario, rules, layout.seed, trial)
    passed = category(rec) == "pass"
    return passed, (rec["time_s"] / layout.oracle_time_s if passed else None)


class Score(TypedDict):
    """One rule text's score (:func:`score`): efficiency None when no trial passed."""

    pass_rate: float
    median_efficiency: float | None
    value: float


def score(
    texts: list[str], layouts: list[Layout], trials: int, imap: Callable, engine: str = "scalar"
) -> list[Score]:
    """Pass rate and median efficiency of each rule text over the layouts × trials."""
    jobs = [(t, layout, k, engine) for t in texts for layout in layouts for k in range(trials)]
    results = list(imap(_evaluate, jobs))
    per = len(layouts) * trials
    out: list[Score] = []
    for i in range(len(texts)):
        chunk = results[i * per : (i + 1) * per]
        passed = sum(p for p, _ in chunk)
        eff = sorted(e for _, e in chunk if e is not None)
        median = eff[len(eff) // 2] if eff else None
        rate = passed / per if per else 0.0
        out.append(
            {
                "pass_rate": round(rate, 6),
                "median_efficiency": median,
                "value": rate - 0.001 * (median or 0.0),
            }
        )
    return out


def require_optuna() -> Any:
    """Optuna, or the one line that says which extra brings it."""
    try:
        import optuna
    except ImportError:
        raise SaRulesError("needs the tune extra: pip install 'sa-rules[tune]'") from None
    return optuna


def tune(
    doc: dict[str, Any],
    params: list[Param],
    train: list[Layout],
    trials: int,
    budget: int,
    seed: int,
    imap: Callable,
    on_batch: Callable[[int, float], None] | None = None,
    engine: str = "scalar",
) -> tuple[dict[str, float], Score, list[dict[str, Any]]]:
    """The best values found, their training score, and every candidate tried (in order)."""
    optuna = require_optuna()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(direction="maximize", sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({p.name: _get(doc, p.path) for p in params}, skip_if_exists=True)
    history: list[dict[str, Any]] = []
    best: tuple[float, dict[str, float], Score] | None = None
    while len(history) < budget:
        asked = [study.ask() for _ in range(min(BATCH, budget - len(history)))]
        values = [
            {
                p.name: (
                    t.suggest_int(p.name, int(p.lo), int(p.hi))
                    if p.integer
                    else t.suggest_float(p.name, p.lo, p.hi)
                )
                for p in params
            }
            for t in asked
        ]
        texts = [dump_rules(with_values(doc, v, params)) for v in values]
        scores = score(texts, train, trials, imap, engine)
        for t, v, s in zip(asked, values, scores, strict=True):
            study.tell(t, s["value"])
            history.append({"values": v, **s})
            if best is None or s["value"] > best[0]:
                best = (s["value"], v, s)
        if on_batch is not None:
            assert best is not None  # a batch asks at least one candidate
            on_batch(len(history), best[0])
    assert best is not None
    return best[1], best[2], history
