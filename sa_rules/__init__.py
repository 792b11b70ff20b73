"""sa-rules: situation-aware locomotion decisions for mobile cobots, as YAML rule sets.

The engine's stages, in the order a tick runs them:
:func:`~sa_rules.perception.perceive` → :func:`~sa_rules.projection.project` →
:func:`~sa_rules.comprehension.evaluate` → :func:`~sa_rules.safety.filter_command`.
The engine never imports the simulator or the CLI.
"""

from sa_rules.common import Action, ArmState
from sa_rules.comprehension import Decision, Evaluation, decide, evaluate
from sa_rules.errors import SaRulesError
from sa_rules.motion import Command, Pose
from sa_rules.perception import perceive
from sa_rules.projection import project
from sa_rules.rules import RuleSet, load_rules, parse_rules
from sa_rules.safety import Verdict, filter_command
from sa_rules.state import Site, SituationState

__all__ = [
    "Action",
    "ArmState",
    "Command",
    "Decision",
    "Evaluation",
    "Pose",
    "RuleSet",
    "SaRulesError",
    "Site",
    "SituationState",
    "Verdict",
    "decide",
    "evaluate",
    "filter_command",
    "load_rules",
    "parse_rules",
    "perceive",
    "project",
]
