"""The `sa-rules` command: outputs, files and exit codes."""

from __future__ import annotations

import csv
import json

from click.testing import CliRunner

from cli.main import main


def invoke(*args: str):
    return CliRunner().invoke(main, list(args), catch_exceptions=False)


def test_help_lists_the_commands():
    """--help names run and trials."""
    res = invoke("--help")
    assert res.exit_code == 0 and "run" in res.output and "trials" in res.output


def test_run_json_is_the_trial_record():
    """run --json prints the trial record with its seed and trial index."""
    res = invoke("run", "s2", "--rules", "situation_aware", "--seed", "3", "--trial", "1", "--json")
    assert res.exit_code == 0
    rec = json.loads(res.output)
    assert (rec["scenario"], rec["method"], rec["seed"], rec["trial"]) == (
        "s2_intersection",
        "situation_aware",
        3,
        1,
    )
    assert rec["success"] is True


def test_run_accepts_paths(tmp_path):
    """A rule file given as a path works as well as a shipped name."""
    from pathlib import Path

    src = Path(__file__).parents[1] / "rules" / "independent.yaml"
    copy = tmp_path / "mine.yaml"
    copy.write_text(src.read_text())
    res = invoke("run", "s1", "--rules", str(copy), "--json")
    assert res.exit_code == 0 and json.loads(res.output)["method"] == "independent"


def test_run_renders_a_table():
    """The default view names the outcome and each robot."""
    res = invoke("run", "s3", "--rules", "situation_aware")
    assert res.exit_code == 0 and "success" in res.output and "recovery" in res.output


def test_unknown_scenario_suggests_the_closest():
    """A misspelt scenario is one line with a suggestion and exit code 2."""
    res = CliRunner().invoke(main, ["run", "s2_intersecton", "--rules", "independent"])
    assert res.exit_code == 2
    assert "did you mean 's2_intersection'?" in res.output
    assert "Traceback" not in res.output


def test_unknown_method_suggests_the_closest():
    """A misspelt rule set name suggests the shipped one."""
    res = CliRunner().invoke(main, ["run", "s1", "--rules", "situation_awre"])
    assert res.exit_code == 2 and "did you mean 'situation_aware'?" in res.output


def test_trials_writes_json_with_cells_overall_and_trials(tmp_path):
    """trials --out x.json writes the protocol, the cells, the overall lines and every trial."""
    out = tmp_path / "r.json"
    res = invoke(
        "trials",
        "-s",
        "s2",
        "-m",
        "fixed_priority",
        "-m",
        "independent",
        "--trials",
        "2",
        "--seeds",
        "2",
        "--workers",
        "1",
        "--out",
        str(out),
    )
    assert res.exit_code == 0, res.output
    doc = json.loads(out.read_text())
    assert set(doc) == {"protocol", "cells", "overall", "trials"}
    assert [c["method"] for c in doc["cells"]] == ["fixed_priority", "independent"]
    assert [c["success_rate"] for c in doc["cells"]] == [1.0, 0.0]
    assert {(t["seed"], t["trial"]) for t in doc["trials"]} == {(0, 0), (1, 0)}
    assert set(doc["cells"][0]) >= {
        "scenario",
        "method",
        "trials",
        "success_rate",
        "time_s",
        "stops",
        "stop_events",
        "conflicts",
        "min_distance_m",
    }


def test_trials_writes_csv_rows(tmp_path):
    """trials --out x.csv writes one row per trial."""
    out = tmp_path / "r.csv"
    res = invoke(
        "trials",
        "-s",
        "s1",
        "-m",
        "independent",
        "--trials",
        "3",
        "--seeds",
        "1",
        "--workers",
        "1",
        "--out",
        str(out),
    )
    assert res.exit_code == 0
    rows = list(csv.DictReader(out.open()))
    assert [r["trial"] for r in rows] == ["0", "1", "2"]
    assert all(r["success"] == "True" for r in rows)


def test_trials_markdown_has_the_paper_columns():
    """--format markdown --paper prints a side-by-side table."""
    res = invoke(
        "trials",
        "-s",
        "s3",
        "-m",
        "situation_aware",
        "--trials",
        "1",
        "--seeds",
        "1",
        "--workers",
        "1",
        "--format",
        "markdown",
        "--paper",
    )
    assert res.exit_code == 0
    assert "| s3_blocked_path | situation_aware | **100.0%** |" in res.output
    assert "19.79 ± 0.12" in res.output


def test_trials_refuses_a_bad_output_name_before_running(tmp_path):
    """An --out that is neither .json nor .csv fails at once and writes nothing."""
    out = tmp_path / "r.txt"
    res = CliRunner().invoke(main, ["trials", "--out", str(out)])
    assert res.exit_code == 2 and "must end in .json, .csv or .jsonl" in res.output
    assert not out.exists()


def test_workers_give_the_serial_results(tmp_path):
    """Two worker processes give exactly the serial campaign."""
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    args = [
        "trials",
        "-s",
        "s1",
        "-s",
        "s2",
        "-m",
        "situation_aware",
        "--trials",
        "2",
        "--seeds",
        "2",
    ]
    assert invoke(*args, "--workers", "1", "--out", str(a)).exit_code == 0
    assert invoke(*args, "--workers", "2", "--out", str(b)).exit_code == 0
    assert a.read_bytes() == b.read_bytes()


def test_installed_command_resolves_shipped_names_from_any_directory(tmp_path):
    """The console script finds the shipped scenarios and rule sets from another directory."""
    import subprocess
    import sys
    from pathlib import Path

    import pytest

    exe = Path(sys.executable).parent / "sa-rules"
    if not exe.exists():
        pytest.skip("sa-rules is not installed next to this Python")
    res = subprocess.run(
        [str(exe), "run", "s3", "--rules", "situation_aware", "--json"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["robots"]["r2"]["path"] == "recovery"


def test_help_imports_neither_the_engine_nor_matplotlib():
    """`sa-rules --help` stays light: pydantic, numpy and matplotlib load only when a command runs."""
    import subprocess
    import sys

    code = (
        "import sys; from click.testing import CliRunner; from cli.main import main; "
        "CliRunner().invoke(main, ['--help']); "
        "print(sorted(m for m in ('pydantic', 'numpy', 'matplotlib') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
