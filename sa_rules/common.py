"""Enumerations at the bottom of the import graph; their values are the YAML spellings."""

from __future__ import annotations

from enum import StrEnum


class Action(StrEnum):
    """What a rule tells a robot to do this tick."""

    PROCEED = "proceed"
    """Follow the active waypoint sequence."""
    YIELD = "yield"
    """Stop in place (a coordinated stop, not a safety stop)."""
    WAIT = "wait"
    """Drive to the scenario's waiting point and hold there."""
    RECOVER = "recover"
    """Switch to the scenario's recovery path and follow it."""
    BACK_OFF = "back_off"
    """Drive back or ahead, away from the robots held up by this one (to the side where that way
    is not free), and give up any claim on the shared zone (a way out of a deadlock)."""


class StationKind(StrEnum):
    """What a station is for: what the arm does there (none: no station, a trial's robot)."""

    NONE = "none"
    SENSING = "sensing"
    PICK = "pick"
    PLACE = "place"


class TaskPhase(StrEnum):
    """Where a robot is in its task (a shift's; in a trial always ``none``)."""

    NONE = "none"
    """No task: a trial's robot, or a shift's robot resting or on its way home."""
    DRIVING = "driving"
    """On its way to its task's next station."""
    WORKING = "working"
    """At a station, its arm working (the arm is out: ``sensing``)."""
    WAITING = "waiting"
    """At a station, done there, waiting for its next station to be free."""


class ArmState(StrEnum):
    """Manipulator posture, used as situation state (the paper's A_i)."""

    SAFE_LOCOMOTION = "safe_locomotion"
    """Arm stowed, robot unloaded and free to drive."""
    LOADED_TRANSPORT = "loaded_transport"
    """Arm holding a load in its transport posture."""
    WAITING = "waiting"
    """Arm in the waiting posture: the robot signals that it is holding back."""
    SENSING = "sensing"
    """Arm extended for sensing; the base should not drive."""
