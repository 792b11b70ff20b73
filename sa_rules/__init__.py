"""sa-rules: situation-aware locomotion decisions for mobile cobots, as YAML rule sets.

The engine's stages, in the order a tick runs them:
:func:`~sa_rules.perception.perceive` → :func:`~sa_rules.projection.project` →
:func:`~sa_rules.comprehension.evaluate` → :func:`~sa_rules.safety.filter_command`.
The engine never imports the simulator or the CLI.

The names below are imported on first use, so that importing one light module (for example
``sa_rules.errors`` from the command line's start-up) does not load pydantic and the engine.
"""

from importlib import import_module
from typing import Any

_EXPORTS = {
    "Action": "sa_rules.common",
    "ArmState": "sa_rules.common",
    "Command": "sa_rules.motion",
    "Pose": "sa_rules.motion",
    "Decision": "sa_rules.comprehension",
    "Evaluation": "sa_rules.comprehension",
    "decide": "sa_rules.comprehension",
    "evaluate": "sa_rules.comprehension",
    "SaRulesError": "sa_rules.errors",
    "perceive": "sa_rules.perception",
    "project": "sa_rules.projection",
    "RuleSet": "sa_rules.rules",
    "load_rules": "sa_rules.rules",
    "parse_rules": "sa_rules.rules",
    "Verdict": "sa_rules.safety",
    "filter_command": "sa_rules.safety",
    "Site": "sa_rules.state",
    "SituationState": "sa_rules.state",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'sa_rules' has no attribute {name!r}")
