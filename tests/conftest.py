"""Shared pytest configuration: hypothesis profiles and the import path of tests/strategies.py.

``CI=true pytest`` loads the "ci" profile (derandomized, so a CI run is reproducible, 100
examples, no deadline); otherwise the "dev" profile (hypothesis' defaults, no deadline: the
first call of a cached rollout or a pydantic model can be slow on a loaded machine).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from hypothesis import settings

_HERE = str(Path(__file__).resolve().parent)
if _HERE not in sys.path:  # `from strategies import ...` whatever the import mode
    sys.path.insert(0, _HERE)

settings.register_profile("ci", derandomize=True, deadline=None, max_examples=100)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")
