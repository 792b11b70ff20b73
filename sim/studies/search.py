"""Failure search: cross-entropy over a family's random draws, as VerifAI's CE sampler does.

Every random draw of a family reads one uniform number ``u`` in [0, 1) under a name (where the
draw is in the file, and which robot). Plain sampling draws ``u`` uniformly; the search keeps,
per name, a distribution over ``BINS`` equal bins of [0, 1), starts uniform, and after each
round of layouts moves it toward the bins that the round's *elite* layouts drew from — those
where some rule set failed (or, while none has, those that came closest: the smallest
separation). A floor keeps every bin possible, so the search keeps exploring. Rounds are
sequential and each is a pure function of the rounds before it, so a search is reproducible
and resumable like plain sampling.
"""

from __future__ import annotations

from typing import Any

from sim.studies.families import Source

BINS = 5
SMOOTHING = 0.5
"""How far one round moves the distribution toward the elite's histogram."""
FLOOR = 0.04
"""No bin's probability falls below this (before renormalising)."""
ELITE = 0.2
"""Share of a round taken as elite when fewer layouts than that failed."""


class SteeredSource(Source):
    """Draws ``u`` from the search's bins for names it steers, uniformly for the rest."""

    def __init__(self, seed: int, index: int, attempt: int, steer: dict[str, list[float]]) -> None:
        super().__init__(seed, index, attempt)
        self.steer = steer

    def draw(self, name: str) -> float:
        probs = self.steer.get(name)
        a, b = float(self.rng.random()), float(self.rng.random())
        if probs is None:
            return a
        acc = 0.0
        for k, p in enumerate(probs):
            acc += p
            if a < acc:
                return (k + b) / len(probs)
        return (len(probs) - 1 + b) / len(probs)


class CrossEntropy:
    def __init__(self) -> None:
        self.probs: dict[str, list[float]] = {}

    def steer(self) -> dict[str, list[float]]:
        return {k: list(v) for k, v in self.probs.items()}

    @staticmethod
    def rounds(n: int) -> list[tuple[int, int]]:
        """Index ranges of the rounds: ten rounds (at least 10 layouts each) over ``n``."""
        size = max(10, -(-n // 10))
        return [(lo, min(n, lo + size)) for lo in range(0, n, size)]

    def update(self, batch: list[dict[str, Any]]) -> None:
        """Move toward the bins the round's elite drew from (solvable layouts only)."""
        scored = []
        for r in batch:
            if not r["oracle"]["solvable"] or not r["draws"]:
                continue
            fails = sum(x["category"] != "pass" for x in r["results"])
            closest = min((x["min_distance_m"] for x in r["results"]), default=0.0)
            scored.append((-fails, closest, r["index"], r["draws"]))
        if not scored:
            return
        scored.sort()
        failing = [s for s in scored if s[0] < 0]
        elite = (
            failing
            if len(failing) >= max(1, int(ELITE * len(scored)))
            else scored[: max(1, int(ELITE * len(scored)))]
        )
        names = sorted({name for *_, draws in elite for name in draws})
        for name in names:
            counts = [0.0] * BINS
            for *_, draws in elite:
                if name in draws:
                    counts[min(int(draws[name] * BINS), BINS - 1)] += 1
            total = sum(counts)
            old = self.probs.get(name, [1.0 / BINS] * BINS)
            new = [
                max(FLOOR, (1 - SMOOTHING) * o + SMOOTHING * c / total)
                for o, c in zip(old, counts, strict=True)
            ]
            s = sum(new)
            self.probs[name] = [round(p / s, 6) for p in new]
