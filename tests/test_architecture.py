"""The import graph is the architecture: cli → sim → sa_rules, and the filter is independent."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).parents[1]


def imported_modules(package: str) -> dict[str, set[str]]:
    out = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        names: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
        out[path.name] = names
    return out


def test_engine_never_imports_sim_or_cli():
    """sa_rules could drive a real robot: it imports neither the simulator nor the CLI."""
    for name, mods in imported_modules("sa_rules").items():
        bad = {m for m in mods if m.split(".")[0] in ("sim", "cli")}
        assert not bad, f"sa_rules/{name} imports {bad}"


def test_sim_never_imports_cli():
    """The simulator does not depend on the command line."""
    for name, mods in imported_modules("sim").items():
        assert not {m for m in mods if m.split(".")[0] == "cli"}, name


def test_safety_filter_does_not_depend_on_the_rule_engine():
    """No rule file can reach the safety filter: it imports nothing of the rule engine."""
    mods = imported_modules("sa_rules")["safety.py"]
    engine = {"sa_rules.rules", "sa_rules.comprehension", "sa_rules.conditions", "sa_rules.facts"}
    assert not mods & engine
