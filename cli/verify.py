"""``sa-rules verify``: what an SMT solver proves about rule sets (see docs/verify.md)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import click

from cli.options import open_rules
from sa_rules.errors import SaRulesError, did_you_mean

NEEDS_Z3 = "verify needs z3: pip install 'sa-rules[verify]'"


def open_properties(name: str):
    """A properties file: a path, or a shipped one by name (rules/properties/NAME.yaml)."""
    from sa_rules.rules import load_properties
    from sim.catalog import resolve

    return load_properties(resolve("properties", name, field="--properties"))


def require_z3() -> None:
    """Exit 2 with one line when the verify extra (z3) is not installed."""
    try:
        import z3  # noqa: F401
    except ImportError:
        click.echo(NEEDS_Z3, err=True)
        sys.exit(2)


@click.command()
@click.argument("rules", nargs=-1, required=True, metavar="RULES...")
@click.option(
    "--properties",
    "properties_files",
    multiple=True,
    metavar="FILE",
    help="A properties-only file (a path, or a shipped name: zone_safety, priority, pair) whose "
    "properties are proven of each of RULES, besides the rule files' own. Repeatable.",
)
@click.option(
    "--property",
    "only",
    multiple=True,
    metavar="ID",
    help="Prove only this property (repeatable); an id no rule set has is an error.",
)
@click.option(
    "--no-findings",
    is_flag=True,
    help="Properties only: skip the findings (unsatisfiable, dead, constant, gap); the exit "
    "code then says whether every property holds.",
)
@click.option(
    "--emit-tests",
    type=click.Path(file_okay=False, path_type=Path),
    metavar="DIR",
    help="Write the properties' counterexamples as a rule test file per rule set "
    "(DIR/NAME.yaml), for `sa-rules test DIR`: they fail until the rules are fixed.",
)
@click.option(
    "--budget",
    "budget_s",
    type=click.FloatRange(min=0),
    default=None,
    metavar="SECONDS",
    help="Time budget per rule set (default: 9.5 s); past it, what is not yet looked at is "
    "reported unknown, never proven. 0: no budget.",
)
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["rich", "json"]),
    default="rich",
    show_default=True,
    help="rich: a table per rule set; json: one document for all of them.",
)
def verify(
    rules: tuple[str, ...],
    properties_files: tuple[str, ...],
    only: tuple[str, ...],
    no_findings: bool,
    emit_tests: Path | None,
    budget_s: float | None,
    fmt: str,
) -> None:
    """Prove facts about rule sets RULES (shipped names or paths) with z3, without running them.

    Finds conditions that never hold, rules that can never decide (with the earlier rules that
    cover them), sub-conditions that are always true or always false where they are evaluated,
    and the gaps where no rule decides; and proves each property (the rule files' own
    `properties:` and those of --properties files) or prints a counterexample, replayed
    through the engine, with a ready-to-paste rule test. Exit code 0 when nothing is found
    and every property holds, 1 otherwise, 2 for bad input. Needs the verify extra (z3-solver).
    """
    require_z3()
    from sa_rules.verify import BUDGET_S
    from sa_rules.verify import verify as verify_rules

    budget = BUDGET_S if budget_s is None else (budget_s or None)

    shared = [p for f in properties_files for p in open_properties(f)]
    rulesets = [open_rules(name) for name in rules]
    plan = []
    for rs in rulesets:
        props = [*rs.properties, *shared]
        ids = [p.id for p in props]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise SaRulesError(
                f"{rs.name}: property id{'s' * (len(dup) > 1)} {', '.join(dup)} given twice "
                "(in the rule file and a --properties file, or in two of them)"
            )
        plan.append((rs, [p for p in props if not only or p.id in only]))
    known = {p.id for _, props in plan for p in props}
    missing = [i for i in only if i not in known]
    if missing:
        every = sorted({p.id for rs in rulesets for p in [*rs.properties, *shared]})
        raise SaRulesError(
            f"no property '{missing[0]}'{did_you_mean(missing[0], every)}"
            + (f"; properties: {', '.join(every)}" if every else "; no property is declared"),
            field="--property",
        )
    if emit_tests is not None and emit_tests.exists() and not emit_tests.is_dir():
        raise SaRulesError("is not a directory", field="--emit-tests")
    reports = [
        verify_rules(rs, properties=props, findings=not no_findings, budget_s=budget)
        for rs, props in plan
    ]
    found = sum(len(r.findings) for r in reports)
    failed = sum(len(r.failed) for r in reports)
    if emit_tests is not None:
        _emit(emit_tests, rulesets, reports)
    if fmt == "json":
        doc = {
            "found": found,
            "properties_failed": failed,
            "rule_sets": [r.as_json() for r in reports],
        }
        click.echo(json.dumps(doc, indent=2))
    else:
        _rich(reports, not no_findings)
    sys.exit(1 if found or failed else 0)


def _emit(directory: Path, rulesets, reports) -> None:
    from sa_rules.verify import rule_test_yaml

    directory.mkdir(parents=True, exist_ok=True)
    for rs, report in zip(rulesets, reports, strict=True):
        if not any(p.tests for p in report.properties):
            continue
        rel = os.path.relpath(Path(rs.source).resolve(), directory.resolve())
        out = directory / f"{rs.name}.yaml"
        out.write_text(rule_test_yaml(rs, report.properties, rel), encoding="utf-8")
        click.echo(f"wrote {out}", err=True)


def _flow(v) -> str:
    import yaml

    return yaml.safe_dump(v, default_flow_style=True, width=10**6).strip()


def _rich(reports, findings: bool) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console()
    for report in reports:
        if findings and not report.findings:
            console.print(f"[bold]{report.name}[/]: nothing found")
        elif report.findings:
            table = Table(
                title=f"{report.name}: {len(report.findings)} found", title_justify="left"
            )
            for column in ("Kind", "Rule", "Finding", "Witness"):
                table.add_column(column, overflow="fold")
            for f in report.findings:
                witness = ", ".join(f"{k} = {json.dumps(v)}" for k, v in (f.witness or {}).items())
                table.add_row(
                    f.kind + ("" if f.certain else " (may)"),
                    f.rule or "–",
                    f.message,
                    witness or "–",
                )
            console.print(table)
        for p in report.properties:
            mark = {"holds": "[green]holds[/]", "fails": "[red]FAILS[/]"}.get(
                p.status, "[yellow]unknown[/]"
            )
            pair = " (pair)" if p.pair else ""
            console.print(
                f"[bold]{report.name}[/]: property {p.id}{pair} {mark}: "
                + escape(f"{p.verdict} — {p.message}"),
                soft_wrap=True,
            )
            cx = p.counterexample
            if cx is None:
                continue
            views = (
                [("", cx)] if "given" in cx else [("robot A: ", cx["a"]), ("robot B: ", cx["b"])]
            )
            for label, view in views:
                who = f"rule '{view['rule']}'" if view["rule"] else "the default action"
                held = f", held: {view['held']}" if view["held"] else ""
                console.print(
                    escape(f"  {label}{_flow(view['given'])}{held} → {view['action']} by {who}"),
                    soft_wrap=True,
                )
            for case in p.tests:
                console.print("  rule test:", soft_wrap=True)
                console.print(escape(f"    - name: {json.dumps(case['name'])}"), soft_wrap=True)
                console.print(escape(f"      given: {_flow(case['given'])}"), soft_wrap=True)
                if "held" in case:
                    console.print(escape(f"      held: {case['held']}"), soft_wrap=True)
                console.print(escape(f"      expect: {_flow(case['expect'])}"), soft_wrap=True)
