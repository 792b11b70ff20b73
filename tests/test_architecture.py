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


PACKAGES = ("sa_rules", "sim", "interop", "cli", "rules", "scenarios")


def module_graph() -> dict[str, set[str]]:
    """Every module of the packages and the modules of the packages it imports (anywhere in
    it, function-local imports too: a cycle through a deferred import is still a cycle)."""
    paths = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            paths[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph: dict[str, set[str]] = {}
    for name, path in paths.items():
        is_package = path.name == "__init__.py"
        here = name if is_package else name.rpartition(".")[0]
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = here.split(".")[: len(here.split(".")) - node.level + 1]
                    base = ".".join([*up, base] if base else up)
                targets = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in paths else base for a in node.names
                ]
            else:
                continue
            edges |= {t for t in targets if t in paths and t != name}
        graph[name] = edges
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle, as the modules along it, or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        path.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == 1:
                return path[path.index(n) :] + [n]
            if n not in state and (found := visit(n)):
                return found
        path.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)):
            return found
    return None


def test_no_import_cycle():
    """No module imports, directly or through others, a module that imports it."""
    cycle = find_cycle(module_graph())
    assert cycle is None, " → ".join(cycle)


def test_the_cycle_finder_finds_a_cycle():
    """find_cycle is not vacuous: a → b → c → a is reported, a DAG is not."""
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_tests_import_no_script_of_benchmarks_or_tools():
    """Tests import the packages, never a script of benchmarks/ or tools/ (through sys.path)."""
    scripts = {p.stem for folder in ("benchmarks", "tools") for p in (ROOT / folder).glob("*.py")}
    for path in sorted((ROOT / "tests").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                names = [node.module]
            else:
                continue
            bad = {n.split(".")[0] for n in names} & scripts
            assert not bad, f"{path.name} imports {bad}"
