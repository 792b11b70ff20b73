"""tools/mutate.py, run as a script: its sites are listed in a stable order, and a run puts the
module back byte for byte."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

TOOL = Path(__file__).parents[1] / "tools" / "mutate.py"
MODULE = '''"""A module to mutate — with a non-ASCII docstring."""


def f(x, flag=True):
    label = "é" + str(x)  # an operator after a two-byte character
    if not flag and x <= 2:
        return x * 1.5
    return label
'''
TESTS = """from mod import f


def test_f():
    assert f(2, False) == 3.0
"""


def mutate(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(TOOL), *args], cwd=cwd, capture_output=True, text=True, timeout=120
    )


def test_the_sites_are_listed_in_source_order_and_the_same_every_time(tmp_path):
    """--list prints every site at its line and character column, identically on a rerun."""
    (tmp_path / "mod.py").write_text(MODULE)
    first = mutate(tmp_path, "mod.py", "--list")
    assert first.returncode == 0, first.stderr
    assert first.stdout == mutate(tmp_path, "mod.py", "--list").stdout
    assert first.stdout.splitlines() == [
        "mod.py:4:14 'True' -> 'False'",
        "mod.py:5:16 '+' -> '-'",
        "mod.py:6:7 'not ' -> ''",
        "mod.py:6:16 'and' -> 'or'",
        "mod.py:6:22 '<=' -> '<'",
        "mod.py:6:25 '2' -> '3'",
        "mod.py:7:17 '*' -> '/'",
        "mod.py:7:19 '1.5' -> '2.5'",
    ]


def test_a_run_reports_each_mutant_and_restores_the_module(tmp_path):
    """A sampled mutant, killed or survived, and the module byte-identical after."""
    (tmp_path / "mod.py").write_bytes(MODULE.encode())
    (tmp_path / "test_mod.py").write_text(TESTS)
    run = mutate(tmp_path, "mod.py", "--tests", "test_mod.py", "--n", "1", "--seed", "1")
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert len(lines) == 2 and lines[-1].startswith("killed ") and lines[-1].endswith(" of 1")
    assert lines[0].startswith("mod.py:") and lines[0].endswith(("  killed", "  survived"))
    assert (tmp_path / "mod.py").read_bytes() == MODULE.encode()
