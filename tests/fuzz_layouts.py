"""Hypothesis strategies over the random layouts of tools/fuzz_safety.py (issue 5).

A layout is named by its seed: ``fuzz_safety.make_layout(seed)`` draws it with
``numpy.random.default_rng(seed)``, so hypothesis only has to choose (and shrink) integers and a
failing example prints the seed to replay with ``python tools/fuzz_safety.py --layout SEED``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hypothesis import strategies as st

TOOLS = Path(__file__).resolve().parents[1] / "tools"
if str(TOOLS) not in sys.path:
    sys.path.insert(0, str(TOOLS))

import fuzz_safety  # noqa: E402

MAX_SEED = 2**32 - 1


def layout_seeds() -> st.SearchStrategy[int]:
    """A layout seed (any non-negative 32-bit integer)."""
    return st.integers(0, MAX_SEED)


def policies() -> st.SearchStrategy[str]:
    """One of the five fuzz policies: the three shipped rule sets, the adversarial loop or the
    back-off fuzz rule set."""
    return st.sampled_from(fuzz_safety.POLICIES)
