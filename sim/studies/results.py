"""Campaign outputs: the results document, per-trial CSV rows, and atomic file writes."""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sa_rules.errors import SaRulesError
from sim.studies.campaign import aggregate

CSV_COLUMNS = [
    "scenario",
    "method",
    "seed",
    "trial",
    "success",
    "time_s",
    "min_distance_m",
    "stop_events",
    "stopped_s",
    "stops",
    "conflict",
    "conflict_at_s",
    "conflict_reason",
    "both_inside_at_s",
    "admitted_at_s",
    "deadlock_at_s",
    "ticks",
]


def document(protocol: dict[str, Any], records: list[dict[str, Any]]) -> dict[str, Any]:
    cells, overall = aggregate(records)
    return {"protocol": protocol, "cells": cells, "overall": overall, "trials": records}


def csv_text(records: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in records:
        w.writerow(r)
    return buf.getvalue()


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename: never half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_results(
    path: str | Path, protocol: dict[str, Any], records: list[dict[str, Any]]
) -> None:
    path = Path(path)
    text = (
        csv_text(records)
        if path.suffix == ".csv"
        else json.dumps(document(protocol, records), indent=1) + "\n"
    )
    try:
        write_atomic(path, text)
    except OSError as exc:
        raise SaRulesError(f"cannot write results ({exc.strerror})", file=path) from None


def trial_key(rec: dict[str, Any]) -> tuple[str, str, int, int]:
    return (rec["scenario"], rec["method"], rec["seed"], rec["trial"])


class TrialLog:
    """An append-only JSON-lines campaign log that loses no finished trial.

    The first line is a header holding the protocol (scenario and rule files with their
    sha256, trials per cell, base seeds); each later line is one finished trial, flushed to
    disk as soon as it is written. A log can be resumed only by the same protocol; a line cut
    short by a kill is dropped on resume.
    """

    def __init__(
        self,
        path: str | Path,
        protocol: dict[str, Any],
        resume: bool,
        key: Callable[[dict[str, Any]], tuple] = trial_key,
    ) -> None:
        self.path = Path(path)
        self.key = key
        """What identifies a line (a trial; a layout for ``stress``), so resuming skips it."""
        self.done: dict[tuple, dict[str, Any]] = {}
        header = {"type": "header", "protocol": protocol}
        if self.path.exists() and not resume:
            raise SaRulesError(
                "already exists: add --resume to continue that campaign, or choose another file",
                file=self.path,
            )
        self.file = self.path.open("a+", encoding="utf-8")
        try:  # one campaign per log: a second one writing into it would duplicate trials
            fcntl.flock(self.file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.file.close()
            raise SaRulesError("is in use by another running campaign", file=self.path) from None
        if self.path.stat().st_size > 0:
            self._read(json.loads(json.dumps(header)))
        else:
            self._write(header)

    def _read(self, header: dict[str, Any]) -> None:
        raw = self.path.read_bytes()
        good = 0  # bytes of complete, parsable lines
        lines = raw.split(b"\n")
        for i, line in enumerate(lines[:-1]):  # the part after the last newline is incomplete
            try:
                obj = json.loads(line)
            except ValueError:
                raise SaRulesError(
                    f"line {i + 1} is not JSON: not a sa-rules trial log", file=self.path
                ) from None
            if i == 0:
                if obj != header:
                    raise SaRulesError(
                        f"was written by another protocol ({_differences(obj, header)}); "
                        "it is not mixed with this campaign",
                        file=self.path,
                    )
            else:
                self.done[self.key(obj)] = obj
            good += len(line) + 1
        if good == 0:
            raise SaRulesError(
                "has no complete header line: not a sa-rules trial log", file=self.path
            )
        if good < len(raw):
            with self.path.open("r+b") as f:  # drop a line cut short by a kill
                f.truncate(good)

    def _write(self, obj: dict[str, Any]) -> None:
        self.file.write(json.dumps(obj) + "\n")
        self.file.flush()
        os.fsync(self.file.fileno())

    def append(self, rec: dict[str, Any]) -> None:
        self._write(rec)
        self.done[self.key(rec)] = rec

    def close(self) -> None:
        self.file.close()


def _differences(found: dict[str, Any], wanted: dict[str, Any]) -> str:
    a = found.get("protocol", {}) if isinstance(found, dict) else {}
    b = wanted["protocol"]
    keys = [k for k in b if a.get(k) != b.get(k)] or ["header"]
    return "differs in " + ", ".join(keys)
