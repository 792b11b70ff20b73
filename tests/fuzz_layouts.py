"""Hypothesis strategies over the random layouts of the safety fuzzer (:mod:`sim.studies.fuzz`).

A layout is named by its seed: ``sim.studies.fuzz.make_layout(seed)`` draws it with
``numpy.random.default_rng(seed)``, so hypothesis only has to choose (and shrink) integers and a
failing example prints the seed to replay with ``sa-rules fuzz --layout SEED``.
"""

from __future__ import annotations

from hypothesis import strategies as st

from sim.studies import fuzz

MAX_SEED = 2**32 - 1


def layout_seeds() -> st.SearchStrategy[int]:
    """A layout seed (any non-negative 32-bit integer)."""
    return st.integers(0, MAX_SEED)


def policies() -> st.SearchStrategy[str]:
    """One of the five fuzz policies: the three shipped rule sets, the adversarial loop or the
    back-off fuzz rule set."""
    return st.sampled_from(fuzz.POLICIES)
