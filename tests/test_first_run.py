"""The first run on a machine: `--engine auto` never waits for the batch engine's compile.

On a cold cache a command runs on the scalar engine (the same records) and starts the compile
in a background process, once, saying so once on stderr; the compiled loop is kept once per
machine, under a key of the package's sources (sim.batch.cache).
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

pytest.importorskip("numba")

import sim.batch  # noqa: E402 - after the skip
from cli.main import main  # noqa: E402
from sim.batch import cache  # noqa: E402

CAMPAIGN = ["trials", "-s", "s2", "--trials", "2", "--seeds", "1", "--workers", "1"]


class Spawned(list):
    """Stands in for subprocess.Popen: records each command instead of starting it."""

    def __call__(self, args, **kwargs):
        self.append(args)


@pytest.fixture
def cold(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Spawned:
    """An empty cache directory, no background process started, no notice printed yet."""
    monkeypatch.setenv("SA_RULES_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv(cache.NO_BACKGROUND, raising=False)
    monkeypatch.setattr(sim.batch, "_NOTICE", [])
    spawned = Spawned()
    monkeypatch.setattr(cache.subprocess, "Popen", spawned)
    return spawned


def _campaign(out: Path, *extra: str) -> tuple[list[dict], str]:
    res = CliRunner().invoke(main, [*CAMPAIGN, "--out", str(out), *extra])
    assert res.exit_code == 0, res.output
    return json.loads(out.read_text())["trials"], res.stderr


def test_a_cold_cache_runs_scalar_and_starts_one_background_compile(cold, tmp_path):
    """auto on a cold cache: the scalar engine's records, one compile started, said once."""
    auto, err = _campaign(tmp_path / "auto.json")
    scalar, _ = _campaign(tmp_path / "scalar.json", "--engine", "scalar")
    assert auto == scalar
    (command,) = cold
    assert command[:2] == [sys.executable, "-c"] and "os.nice(19); " in command[2]
    names = [Path(f).name for f in command[3:]]
    assert names == ["independent.yaml", "fixed_priority.yaml", "situation_aware.yaml"]
    assert err.count("compiling the batch engine in the background") == 1
    assert "this run uses the scalar engine" in err
    _campaign(tmp_path / "again.json")  # the same process again: no second notice or process
    assert len(cold) == 1


def test_a_compile_under_way_is_not_started_again(cold, capsys):
    """While another process holds the compile lock, none is started; the notice says why."""
    with cache._locked(blocking=True):
        assert cache.compile_in_background() is False
        sim.batch.start_background_compile()
    assert cold == []
    assert "being compiled by another process" in capsys.readouterr().err


def test_the_background_compile_can_be_switched_off(cold, monkeypatch, capsys):
    """SA_RULES_NO_BACKGROUND_COMPILE: no process, and the notice names the variable."""
    monkeypatch.setenv(cache.NO_BACKGROUND, "1")
    sim.batch.start_background_compile()
    assert cold == []
    assert cache.NO_BACKGROUND in capsys.readouterr().err


def test_the_cache_key_follows_every_source_of_the_package(tmp_path, monkeypatch):
    """A change to any module of sim/batch, not only the loop's, is a new key; undone, the old."""
    copy = tmp_path / "batch"
    shutil.copytree(cache.PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(cache, "PACKAGE", copy)
    key = cache.source_key()
    assert key == cache.source_key() and len(key) == 16
    core = copy / "core.py"
    text = core.read_text()
    core.write_text(text + "# a comment\n")
    assert cache.source_key() != key
    core.write_text(text)
    assert cache.source_key() == key
    assert cache.loop_dir() == cache.cache_dir() / "loop" / key


def test_an_unready_cache_is_not_taken_for_a_compiled_one(cold):
    """A lock file or a half-filled directory is not the ready mark."""
    cache.loop_dir().mkdir(parents=True)
    (cache.loop_dir() / "lock").touch()
    assert not sim.batch.ready()
    (cache.loop_dir() / "ready").touch()
    assert sim.batch.ready()


@pytest.mark.batch
def test_the_compiled_loop_gives_the_cold_runs_records(cold, tmp_path, monkeypatch):
    """The batch engine, from the machine's cache, writes what the cold run wrote."""
    auto, _ = _campaign(tmp_path / "auto.json")
    monkeypatch.undo()  # the machine's own cache, where the loop is compiled
    batch, err = _campaign(tmp_path / "batch.json", "--engine", "batch")
    assert batch == auto
    assert sim.batch.ready() and "scalar engine" not in err


@pytest.mark.batch
def test_the_background_process_loads_the_loop_and_the_kernels(tmp_path):
    """The command the background compile runs works (here from the machine's warm cache)."""
    import subprocess

    rules = str(Path(__file__).parents[1] / "rules" / "situation_aware.yaml")
    code = "import os; " + cache._COMPILE + "; print(sim.batch.ready())"
    done = subprocess.run(
        [sys.executable, "-c", code.replace("import sys;", "import sys, sim.batch;"), rules],
        cwd=cache.PACKAGE.parents[1], capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "True"


def test_an_unwritable_cache_runs_scalar_and_says_why(cold, tmp_path, monkeypatch):
    """A cache path that cannot be a directory: auto runs scalar, says why in one line."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("SA_RULES_CACHE", str(blocker / "cache"))
    assert cache.unwritable() is not None and not sim.batch.ready()
    auto, err = _campaign(tmp_path / "auto.json")
    scalar, _ = _campaign(tmp_path / "scalar.json", "--engine", "scalar")
    assert auto == scalar and cold == []
    (line,) = [x for x in err.splitlines() if "scalar engine" in x]
    assert f"the cache directory {blocker / 'cache'} cannot be written" in line


@pytest.mark.batch
def test_batch_with_an_unwritable_cache_is_one_line(tmp_path, monkeypatch):
    """--engine batch where the kernels cannot be written: one line, exit 2, no traceback."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("SA_RULES_CACHE", str(blocker / "cache"))
    rules = tmp_path / "r.yaml"  # a rule set whose kernel no process has loaded
    rules.write_text(
        Path(cache.PACKAGE.parents[1], "rules", "independent.yaml")
        .read_text()
        .replace("name: independent", "name: independent_copy")
        .replace("action: proceed", "action: proceed\n    hold_until: self.at_goal", 1)
    )
    res = CliRunner().invoke(main, [*CAMPAIGN, "-m", str(rules), "--engine", "batch"])
    assert res.exit_code == 2, res.output
    assert res.stderr.splitlines()[-1].startswith("error: --engine: cannot write the batch")
