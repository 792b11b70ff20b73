"""The Dask backend: the local pool's records, in order, streamed to the log, on a LocalCluster."""

from __future__ import annotations

import json
import logging
import operator
import sys
import time

import pytest
from click.testing import CliRunner
from distributed import LocalCluster
from test_resume import ARGS, records

import sim.parallel
from cli.main import main
from sa_rules.rules import load_rules
from sim.catalog import PAPER_METHODS, PAPER_SCENARIOS, resolve
from sim.parallel import imap
from sim.scenario import load_scenario
from sim.studies.campaign import plan, run_jobs


@pytest.fixture(scope="module")
def cluster():
    """One 2-worker cluster for the module, reached by its address as a remote one would be."""
    with LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        dashboard_address="127.0.0.1:0",
        silence_logs=logging.ERROR,
    ) as c:
        yield c


@pytest.fixture(scope="module")
def jobs():
    """40 trials over the paper's 3 scenarios × 3 methods, two base seeds."""
    scenarios = [load_scenario(resolve("scenarios", s)) for s in PAPER_SCENARIOS]
    rulesets = [load_rules(resolve("rules", m)) for m in PAPER_METHODS]
    return plan(scenarios, rulesets, 5, [0, 1])[:40]


def invoke(*args: str):
    return CliRunner().invoke(main, [*ARGS, *args])


def test_records_equal_the_local_pool(cluster, jobs):
    """--dask at an address and --dask local give the pool's records, as JSON text, in order."""
    pool = json.dumps(run_jobs(jobs, 2))
    assert json.dumps(run_jobs(jobs, 2, dask=cluster.scheduler_address)) == pool
    assert json.dumps(run_jobs(jobs, 2, dask="local")) == pool


def test_results_come_in_task_order(cluster):
    """Many chunks, more than the window holds, still yield in task order."""
    assert list(imap(operator.neg, range(2000), dask=cluster.scheduler_address)) == [
        -i for i in range(2000)
    ]


def test_a_long_run_keeps_a_bounded_window_and_close_cancels_it(cluster):
    """Only a few chunks are ever queued; closing the generator cancels them."""
    results = imap(operator.neg, range(100_000), dask=cluster.scheduler_address)
    assert next(results) == 0
    assert len(cluster.scheduler.tasks) <= 2 * sim.parallel.DASK_WINDOW
    results.close()
    deadline = time.monotonic() + 10
    while cluster.scheduler.tasks and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not cluster.scheduler.tasks


def test_log_and_resume_on_dask_equal_the_local_run(cluster, tmp_path):
    """A --dask campaign logs every trial; a cut log resumed on Dask equals the local log."""
    address = cluster.scheduler_address
    local, cut = tmp_path / "local.jsonl", tmp_path / "cut.jsonl"
    assert invoke("--out", str(local)).exit_code == 0
    res = invoke("--out", str(cut), "--dask", address)
    assert res.exit_code == 0, res.output
    assert records(cut) == records(local)
    lines = cut.read_bytes().split(b"\n")
    cut.write_bytes(b"\n".join(lines[:6]) + b"\n" + lines[6][:40])  # header, 5 trials, half a line
    res = invoke("--out", str(cut), "--resume", "--dask", address)
    assert res.exit_code == 0, res.output
    assert "7 trials run, 5 resumed" in res.output
    assert records(cut) == records(local)


def test_missing_extra_is_one_line(monkeypatch):
    """Without distributed installed, --dask names the extra to install, exit code 2."""
    monkeypatch.setitem(sys.modules, "distributed", None)
    res = invoke("--dask", "local")
    assert res.exit_code == 2
    assert res.output == "error: --dask: needs the dask extra: pip install 'sa-rules[dask]'\n"


@pytest.mark.parametrize(
    ("address", "message"),
    [
        ("tcp://127.0.0.1:9", "cannot reach a Dask scheduler at tcp://127.0.0.1:9 (waited 0.5 s)"),
        ("127.0.0.1", "expected 'local' or a scheduler address tcp://HOST:PORT (got '127.0.0.1')"),
    ],
)
def test_bad_address_is_one_line(monkeypatch, address, message):
    """An unreachable or malformed scheduler address is one line and exit code 2."""
    monkeypatch.setattr(sim.parallel, "DASK_TIMEOUT_S", 0.5)
    res = invoke("--dask", address)
    assert res.exit_code == 2
    assert res.output == f"error: --dask: {message}\n"


def test_stress_on_dask_gives_the_local_pool_results(cluster):
    """Layouts, oracle verdicts and every trial equal the pool's; a search reuses one client."""
    from sim.studies.families import load_family
    from sim.studies.stress import stream

    family = load_family(resolve("families", "crossing"))  # two robots: the cheapest family
    rules = tuple(str(resolve("rules", m)) for m in ("fixed_priority", "situation_aware"))
    for search in (False, True):
        pool = list(stream(family, rules, 20, 0, search=search, workers=2))
        dask = list(stream(family, rules, 20, 0, search=search, dask=cluster.scheduler_address))
        assert json.dumps(dask) == json.dumps(pool)
