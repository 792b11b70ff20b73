"""Text fields of the YAML files: identifiers, titles and descriptions, each bounded.

Every name, id and title ends up in a terminal table, a trace line or a plot title, so each has
a bounded length and a character set (no markup brackets, no control characters), and free
text a bounded length. A value over its bound is refused with the one-line error, which shows
it abridged: a pasted 75,000-character string is not echoed back whole.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BeforeValidator, Field

MAX_ID = 64
MAX_TITLE = 120
MAX_DESCRIPTION = 2000
SHOWN = 20
"""How many characters of an over-long value an error message shows."""

SCENARIO_NAME = r"^[a-z0-9_]+$"
RULE_ID = r"^[a-z0-9][a-z0-9_-]*$"
NAME = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"
ROBOT_ID = r"^[A-Za-z0-9_-]+$"
ONE_LINE = r"^[^\x00-\x1f\x7f]*$"


class _Abridged(str):
    """A string longer than its field allows: its repr (the error's "got") is abridged."""

    __slots__ = ()

    def __repr__(self) -> str:
        head = repr(str(self[:SHOWN]))
        return f"{head[:-1]}…{head[-1]}, {len(self)} characters"


def _abridging(limit: int) -> BeforeValidator:
    return BeforeValidator(lambda v: _Abridged(v) if isinstance(v, str) and len(v) > limit else v)


def bounded(limit: int, pattern: str | None = None) -> Any:
    """A ``str`` of at most ``limit`` characters matching ``pattern`` (one YAML-facing field)."""
    return Annotated[str, Field(max_length=limit, pattern=pattern), _abridging(limit)]


ScenarioName = bounded(MAX_ID, SCENARIO_NAME)
RuleSetName = bounded(MAX_ID, NAME)
RuleId = bounded(MAX_ID, RULE_ID)
RobotId = bounded(MAX_ID, ROBOT_ID)
ZoneId = bounded(MAX_ID, ROBOT_ID)
Title = bounded(MAX_TITLE, ONE_LINE)
Description = bounded(MAX_DESCRIPTION)
