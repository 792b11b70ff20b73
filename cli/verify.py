"""``sa-rules verify``: what an SMT solver proves about rule sets (see docs/verify.md)."""

from __future__ import annotations

import json
import sys

import click

from cli.options import open_rules

NEEDS_Z3 = "verify needs z3: pip install 'sa-rules[verify]'"


@click.command()
@click.argument("rules", nargs=-1, required=True, metavar="RULES...")
@click.option(
    "--format",
    "fmt",
    type=click.Choice(["rich", "json"]),
    default="rich",
    show_default=True,
    help="rich: a table per rule set; json: one document for all of them.",
)
def verify(rules: tuple[str, ...], fmt: str) -> None:
    """Prove facts about rule sets RULES (shipped names or paths) with z3, without running them.

    Finds conditions that never hold, rules that can never decide (with the earlier rules that
    cover them), sub-conditions that are always true or always false where they are evaluated,
    and the gaps where no rule decides. Exit code 0 when nothing is found, 1 when something
    is, 2 for bad input. Needs the verify extra (z3-solver).
    """
    try:
        import z3  # noqa: F401
    except ImportError:
        click.echo(NEEDS_Z3, err=True)
        sys.exit(2)
    from sa_rules.verify import verify as verify_rules

    reports = [verify_rules(open_rules(name)) for name in rules]
    found = sum(len(r.findings) for r in reports)
    if fmt == "json":
        doc = {"found": found, "rule_sets": [r.as_json() for r in reports]}
        click.echo(json.dumps(doc, indent=2))
    else:
        _rich(reports)
    sys.exit(1 if found else 0)


def _rich(reports) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console()
    for report in reports:
        if not report.findings:
            console.print(f"[bold]{report.name}[/]: nothing found")
            continue
        table = Table(title=f"{report.name}: {len(report.findings)} found", title_justify="left")
        for column in ("Kind", "Rule", "Finding", "Witness"):
            table.add_column(column, overflow="fold")
        for f in report.findings:
            witness = ", ".join(f"{k} = {json.dumps(v)}" for k, v in (f.witness or {}).items())
            table.add_row(
                f.kind + ("" if f.certain else " (may)"), f.rule or "–", f.message, witness or "–"
            )
        console.print(table)
