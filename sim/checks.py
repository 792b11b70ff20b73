"""`sa-rules check`: every problem in rule set and scenario files, without running them."""

from __future__ import annotations

from pathlib import Path

from sa_rules.errors import SaRulesError, UnreadableFile
from sa_rules.loading import kind_of, read_yaml, validate_all
from sa_rules.rules import compile_all, lint_rules
from sa_rules.ruletests import RuleTestFile
from sim.faults import FaultsFile
from sim.scenario import ScenarioFile, assemble, geometry_problems, prepare, with_fleet
from sim.studies.families import CHECK_SAMPLES, Family, FamilyFile


def check_file(path: str | Path) -> list[SaRulesError]:
    """All problems of one file, in file order; raises UnreadableFile when it cannot be read.

    The kind is told by the content: a mapping with ``rules`` is a rule set, one with
    ``robots`` a scenario.
    """
    try:
        doc = read_yaml(path)
    except UnreadableFile:
        raise
    except SaRulesError as exc:  # YAML syntax and the like: a problem in the file
        return [exc]
    data = doc.data
    kind = kind_of(data)
    if kind == "rule test":
        problems = validate_all(RuleTestFile, doc)[1]
    elif kind == "rule set":
        ruleset, problems = compile_all(doc)
        if ruleset is not None:
            problems += lint_rules(ruleset, doc)
    elif kind == "scenario family":
        problems = family_problems(doc)
    elif kind == "scenario":
        spec, problems = validate_all(ScenarioFile, doc)
        if spec is not None:
            problems = site_problems(spec, doc)
    elif kind == "faults":
        problems = validate_all(FaultsFile, doc)[1]
    else:
        problems = [
            SaRulesError(
                "neither a rule set (no 'rules' key), a rule test ('rules' naming a file), a scenario (no 'robots' key), a scenario family (no 'family' key) nor a faults file (no 'faults' key)",
                file=doc.file,
                line=1,
            )
        ]
    return sorted(problems, key=lambda p: p.line or 0)


def family_problems(doc) -> list[SaRulesError]:
    """A family's structure and expressions, then CHECK_SAMPLES draws of it: the mistakes that
    only show when a number is drawn (``uniform(a, b)`` with a > b from named values, a
    type or range a sample breaks) and a family that cannot make valid layouts."""
    spec, problems = validate_all(FamilyFile, doc)
    if spec is None:
        return problems
    try:
        family = Family(spec, doc)
        for index in range(CHECK_SAMPLES):
            family.sample(0, index)
    except SaRulesError as exc:
        return [exc]
    return []


def site_problems(spec: ScenarioFile, doc) -> list[SaRulesError]:
    """A valid scenario's zone form and map (loaded: a missing or unreadable image, a map too
    large, are its problems), its geometry against the map, and its planned routes."""
    try:
        spec, occupancy = prepare(spec, doc)
    except SaRulesError as exc:
        if (
            exc.file != doc.file or exc.field == "map"
        ):  # the map cannot be read: as a file that cannot be
            raise UnreadableFile(
                exc.message, file=exc.file, line=exc.line, field=exc.field
            ) from None
        return [exc]
    if not spec.robots:  # a shift site: its largest fleet
        try:
            spec = with_fleet(spec, doc, len(spec.depots))
        except SaRulesError as exc:
            return [exc]
    elif len(spec.robots) < 2:
        return [doc.error(("robots",), f"give at least 2 robots (got {len(spec.robots)})")]
    problems = geometry_problems(spec, doc, occupancy)
    if not problems:
        try:
            assemble(spec, doc, occupancy, doc.file, doc.sha256)
        except SaRulesError as exc:
            problems = [exc]
    return problems
