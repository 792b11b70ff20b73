"""The paper's Table I, as published (100 trials per row), for side-by-side comparison."""

from __future__ import annotations

# (scenario, method): (success rate, time mean, time std, stops mean, stops std, conflicts mean)
TABLE_I: dict[tuple[str, str], tuple[float, float, float, float, float, float]] = {
    ("s1_loaded_priority", "independent"): (1.0, 14.36, 0.05, 0.0, 0.0, 1.0),
    ("s1_loaded_priority", "fixed_priority"): (0.0, 55.01, 0.03, 0.0, 0.0, 0.0),
    ("s1_loaded_priority", "situation_aware"): (1.0, 30.58, 0.14, 0.0, 0.0, 0.0),
    ("s2_intersection", "independent"): (0.0, 50.02, 0.04, 159.29, 1.44, 1.0),
    ("s2_intersection", "fixed_priority"): (1.0, 21.36, 0.09, 0.0, 0.0, 0.0),
    ("s2_intersection", "situation_aware"): (1.0, 21.36, 0.09, 0.0, 0.0, 0.0),
    ("s3_blocked_path", "independent"): (0.0, 70.02, 0.04, 117.39, 0.84, 0.0),
    ("s3_blocked_path", "fixed_priority"): (0.0, 70.01, 0.03, 112.48, 1.81, 0.0),
    ("s3_blocked_path", "situation_aware"): (1.0, 19.79, 0.12, 0.0, 0.0, 0.0),
}
OVERALL = {"independent": 1 / 3, "fixed_priority": 1 / 3, "situation_aware": 1.0}
