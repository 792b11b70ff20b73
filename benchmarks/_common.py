"""Shared by the benchmark scripts: the header line (machine, Python, date) and percentiles."""

from __future__ import annotations

import datetime
import os
import platform


def header(title: str) -> None:
    """Print what was measured, on which machine, with which Python, and when."""
    cpu = platform.processor() or platform.machine()
    print(f"# {title}")
    print(
        f"# machine: {cpu} ({platform.machine()}), {os.cpu_count()} CPUs, "
        f"{platform.system()} {platform.release()}"
    )
    print(
        f"# Python {platform.python_version()} ({platform.python_implementation()}), "
        f"{datetime.datetime.now().isoformat(sep=' ', timespec='seconds')}, "
        f"load average {os.getloadavg()[0]:.2f} (other processes share the CPUs)"
    )
    print()


def percentile(xs: list[float], q: float) -> float:
    """Nearest-rank percentile (``q`` in 0..100) of a non-empty list."""
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, round(q / 100 * len(s) + 0.5) - 1))]


def median(xs: list[float]) -> float:
    return percentile(xs, 50)
