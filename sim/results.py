"""Campaign outputs: the results document, per-trial CSV rows, and atomic file writes."""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from sa_rules.errors import SaRulesError
from sim.campaign import aggregate

CSV_COLUMNS = [
    "scenario",
    "method",
    "seed",
    "trial",
    "success",
    "time_s",
    "min_distance_m",
    "stops",
    "stopped_s",
    "conflict",
    "conflict_at_s",
    "conflict_reason",
    "both_inside_at_s",
    "admitted_at_s",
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
