# yaml-language-server: $schema=../schemas/rules.schema.json
name: fixed_priority
description: >
  Prioritised coordination: robot 1 always wins a predicted or shared-zone conflict; the other
  robot holds at its waiting point outside the zone, or stops, until the conflict has cleared.
  It knows nothing of load, arm state or blocked routes.
priority:
  weights: {alpha: 0.0, beta: 0.0, gamma: 0.0, delta: 0.0}
rules:
  - id: robot1-has-priority
    description: Robot 1 always proceeds.
    when: self.index == 1
    action: proceed
  - id: wait-outside-zone
    description: Hold at the waiting point while robot 1 is in or approaching the shared zone.
    when: self.zone.approaching and (other.zone.inside or other.zone.approaching)
    action: wait
    hold_until: not other.zone.inside and not other.zone.approaching
  - id: yield-predicted-conflict
    description: Stop in place while a conflict with robot 1 is predicted.
    when: projection.robot_conflict or projection.zone_conflict
    action: yield
  - id: follow-default-path
    description: No conflict predicted, so follow the default waypoint sequence.
    when: not self.at_goal
    action: proceed
default_action: yield
