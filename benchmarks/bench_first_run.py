"""The first run on a machine: the README's first campaign on a cold cache, against the same
campaign on the scalar engine, and warm.

    python benchmarks/bench_first_run.py [--repeats 3] [-- extra trials options]

Each repeat empties a fresh cache directory (``$SA_RULES_CACHE``) before each timed command and
runs, in turn: ``sa-rules trials`` (``--engine auto``: on a cold cache it runs on the scalar
engine and starts the batch engine's compile in the background), then, once that compile has
finished (its time is reported too), the same command warm; then, in an emptied cache,
``sa-rules trials --engine scalar``. Every command writes its results, and the records of all
three must be the same. Times are whole-process wall seconds; quote medians and the ratio.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import header, median

EXE = Path(sys.executable).parent / "sa-rules"


def timed(args: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run([str(EXE), *args], env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def wait_for_compile(cache: Path, since: float) -> float:
    """Seconds from ``since`` until the background compile left its ready mark."""
    while not any((d / "ready").exists() for d in (cache / "loop").glob("*") if d.is_dir()):
        time.sleep(0.2)
    return time.perf_counter() - since


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("extra", nargs="*", help="more options for sa-rules trials (after --)")
    args = ap.parse_args()
    header("first run: sa-rules trials on a cold cache (auto) vs --engine scalar, and warm")
    root = Path(tempfile.mkdtemp(prefix="sa-rules-first-run-"))
    cache = root / "cache"
    env = {**os.environ, "SA_RULES_CACHE": str(cache)}
    rows: dict[str, list[float]] = {"cold auto": [], "scalar": [], "compile": [], "warm": []}
    outs = {k: root / f"{k.replace(' ', '_')}.json" for k in ("cold auto", "scalar", "warm")}
    for _ in range(args.repeats):
        shutil.rmtree(cache, ignore_errors=True)
        t0 = time.perf_counter()
        rows["cold auto"].append(
            timed(["trials", *args.extra, "--out", str(outs["cold auto"])], env)
        )
        rows["compile"].append(wait_for_compile(cache, t0))
        rows["warm"].append(timed(["trials", *args.extra, "--out", str(outs["warm"])], env))
        shutil.rmtree(cache, ignore_errors=True)
        rows["scalar"].append(
            timed(["trials", *args.extra, "--engine", "scalar", "--out", str(outs["scalar"])], env)
        )
        trials = [json.loads(p.read_text())["trials"] for p in outs.values()]
        assert trials[0] == trials[1] == trials[2], "the three runs' records differ"
    for name, xs in rows.items():
        what = "until the background compile was done" if name == "compile" else "wall"
        print(
            f"{name:>10s}: median {median(xs):6.2f} s  ({what}; {', '.join(f'{x:.2f}' for x in xs)})"
        )
    ratio = [a / b for a, b in zip(rows["cold auto"], rows["scalar"], strict=True)]
    print(
        f"cold auto / scalar: median {median(ratio):.3f} ({', '.join(f'{r:.3f}' for r in ratio)})"
    )
    print("records: the same in all three runs")
    shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
