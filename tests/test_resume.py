"""Campaign logs: every finished trial is kept, a campaign resumes to the uninterrupted result."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from click.testing import CliRunner

from cli.main import main

ARGS = ["trials", "-s", "s1", "-s", "s2", "-m", "independent", "-m", "situation_aware",
        "--trials", "3", "--seeds", "2", "--workers", "1"]  # fmt: skip


def invoke(*args: str):
    return CliRunner().invoke(main, [*ARGS, *args])


def records(path: Path) -> tuple[dict, list[str]]:
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    return lines[0], sorted(json.dumps(x, sort_keys=True) for x in lines[1:])


def test_log_has_a_header_and_one_line_per_trial(tmp_path):
    """A .jsonl log starts with the protocol (with file hashes), then one line per trial."""
    log = tmp_path / "c.jsonl"
    assert invoke("--out", str(log)).exit_code == 0
    header, recs = records(log)
    assert header["type"] == "header"
    assert [m["name"] for m in header["protocol"]["methods"]] == ["independent", "situation_aware"]
    assert all(len(m["sha256"]) == 64 for m in header["protocol"]["methods"])
    assert len(recs) == 12


def test_resume_after_a_kill_runs_only_the_missing_trials(tmp_path):
    """A log cut mid-line by a kill resumes to exactly the uninterrupted campaign."""
    full, cut = tmp_path / "full.jsonl", tmp_path / "cut.jsonl"
    assert invoke("--out", str(full)).exit_code == 0
    lines = full.read_bytes().split(b"\n")
    cut.write_bytes(b"\n".join(lines[:5]) + b"\n" + lines[5][:40])  # header, 4 trials, half a line
    res = invoke("--out", str(cut), "--resume")
    assert res.exit_code == 0, res.output
    assert "8 trials run, 4 resumed" in res.output
    assert records(cut) == records(full)


def test_resume_of_a_complete_log_runs_nothing(tmp_path):
    """Resuming a finished campaign runs no trial and prints the same table."""
    log = tmp_path / "c.jsonl"
    first = invoke("--out", str(log))
    again = invoke("--out", str(log), "--resume")
    assert "0 trials run, 12 resumed" in again.output
    assert first.output.split("12 trials run")[0].strip() in again.output


def test_existing_log_is_not_overwritten_without_resume(tmp_path):
    """Writing into an existing log needs --resume; the log is left as it was."""
    log = tmp_path / "c.jsonl"
    invoke("--out", str(log))
    before = log.read_bytes()
    res = invoke("--out", str(log))
    assert res.exit_code == 2 and "already exists: add --resume" in res.output
    assert log.read_bytes() == before


def test_log_of_another_protocol_is_refused(tmp_path):
    """A log written with other rule files or trial counts is not mixed in."""
    log = tmp_path / "c.jsonl"
    invoke("--out", str(log))
    other = [*ARGS]
    other[other.index("--trials") + 1] = "4"
    res = CliRunner().invoke(main, [*other, "--out", str(log), "--resume"])
    assert res.exit_code == 2
    assert "was written by another protocol (differs in trials_per_cell)" in res.output


def test_resume_needs_a_jsonl_log():
    """--resume without a .jsonl --out is one clear line."""
    res = invoke("--resume")
    assert res.exit_code == 2 and "--resume: needs --out FILE.jsonl" in res.output


def test_ctrl_c_stops_cleanly_and_the_campaign_resumes(tmp_path):
    """SIGINT mid-campaign: a short message, exit 130, saved trials kept; --resume finishes it."""
    exe = Path(sys.executable).parent / "sa-rules"
    log = tmp_path / "c.jsonl"
    args = [
        str(exe),
        "trials",
        "-s",
        "s3",
        "--trials",
        "40",
        "--seeds",
        "2",
        "--workers",
        "2",
        "--engine",
        "scalar",  # slow enough to be interrupted midway (the batch engine is done in a second)
        "--out",
        str(log),
    ]
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and (not log.exists() or log.read_text().count("\n") < 4):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130
    assert "interrupted;" in err and "--resume" in err and "Traceback" not in err
    saved = log.read_text().count("\n") - 1
    assert 3 <= saved < 120
    done = subprocess.run([*args, "--resume"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and f"{120 - saved} trials run, {saved} resumed" in done.stderr
    _, recs = records(log)
    assert len(recs) == 120 and len(set(recs)) == 120
