"""The README and docs/ pages point at things that exist: links, commands, scripts, modules."""

from __future__ import annotations

import importlib.util
import re
from functools import cache
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from cli.main import main

ROOT = Path(__file__).parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```.*?^```", re.S | re.M)
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
COMMAND = re.compile(r"(?:^|[\s/])sa-rules((?:[ \t]+[a-z][a-z-]*)+)", re.M)
SCRIPT = re.compile(r"\bpython3?\s+((?:tools|benchmarks)/[\w/]+\.py)")
MODULE = re.compile(r"\bpython3?\s+-m\s+([\w.]+)")
OWN = {"sa_rules", "sim", "cli", "interop", "rules", "scenarios", "tools", "benchmarks", "tests"}


def rel(page: Path) -> str:
    return str(page.relative_to(ROOT))


def prose(text: str) -> str:
    """The page without its fenced blocks and inline code (where nothing is a link)."""
    return re.sub(r"`[^`\n]*`", "", FENCE.sub("", text))


def code(text: str) -> str:
    return "\n".join(m.group(0) for m in FENCE.finditer(text))


@cache
def anchors(page: Path) -> set[str]:
    """GitHub's heading ids: lowercase, punctuation dropped, spaces to '-', repeats numbered."""
    seen: dict[str, int] = {}
    ids = set()
    for line in FENCE.sub("", page.read_text()).splitlines():
        if m := re.match(r"#{1,6}\s+(.*)", line):
            slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower()).replace(" ", "-")
            n = seen.get(slug, 0)
            ids.add(f"{slug}-{n}" if n else slug)
            seen[slug] = n + 1
    return ids


def test_readme_is_short():
    """The README stays a user's page: at most 400 lines."""
    lines = len((ROOT / "README.md").read_text().splitlines())
    assert lines <= 400, f"README.md: {lines} lines"


def test_relative_links_resolve():
    """Every relative link names an existing file, and an #anchor an existing heading."""
    broken = []
    for page in PAGES:
        for target in LINK.findall(prose(page.read_text())):
            if re.match(r"[a-z]+:", target):
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            if not dest.exists():
                broken.append(f"{rel(page)}: {target}: no such file")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                broken.append(f"{rel(page)}: {target}: no such heading")
    assert not broken, "\n".join(broken)


def named_commands() -> dict[tuple[str, ...], str]:
    """Each distinct (sub)command a code block names, with a page that names it."""
    found: dict[tuple[str, ...], str] = {}
    for page in PAGES:
        for m in COMMAND.finditer(code(page.read_text())):
            words = m.group(1).split()
            sub = main.commands.get(words[0])
            n = 2 if isinstance(sub, click.Group) and len(words) > 1 else 1
            if words[0] == "schema" and len(words) > 1:
                n = 2  # a schema kind is an argument: checked by printing it
            found.setdefault(tuple(words[:n]), rel(page))
    return found


@pytest.mark.parametrize("words", sorted(named_commands()), ids=" ".join)
def test_named_subcommands_exist(words):
    """`sa-rules SUB --help` exits 0 for each subcommand a page shows (schema KIND prints)."""
    args = list(words) if words[0] == "schema" else [*words, "--help"]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == 0, (
        f"{named_commands()[words]}: sa-rules {' '.join(args)}: {result.output}"
    )


def test_named_scripts_and_modules_exist():
    """Every `python tools/X.py`, `python benchmarks/X.py` and `python -m X` names a real one."""
    missing = []
    for page in PAGES:
        text = page.read_text()
        for script in SCRIPT.findall(text):
            if not (ROOT / script).is_file():
                missing.append(f"{rel(page)}: {script}")
        for module in MODULE.findall(text):
            top = module.split(".")[0]
            path = ROOT / module.replace(".", "/")
            if top in OWN:
                ok = path.with_suffix(".py").is_file() or (path / "__main__.py").is_file()
            else:
                ok = importlib.util.find_spec(top) is not None
            if not ok:
                missing.append(f"{rel(page)}: python -m {module}")
    assert not missing, "\n".join(sorted(set(missing)))
