# yaml-language-server: $schema=../../schemas/rules.schema.json
name: situation_aware
description: >
  Situation-aware locomotion: priority from load, urgency, distance to the shared zone and
  predicted conflicts; a robot whose route is blocked by an obstacle takes its recovery path;
  the lower-priority robot waits outside the shared zone until the higher-priority robot has
  cleared it; the arm in sensing posture keeps the base still.
priority:
  # P_i = alpha L_i + beta Q_i - gamma D_i - delta C_i
  weights: {alpha: 10.0, beta: 2.0, gamma: 0.5, delta: 1.0}
  tie_margin: 0.25
rules:
  - id: hold-while-sensing
    description: The arm is extended for sensing, so the base does not drive (until the arm posture changes).
    when: self.arm == 'sensing' and not self.at_goal
    action: yield
  - id: recover-blocked-route
    description: An obstacle box lies on the remaining default route, so switch to the recovery path.
    when: self.route.blocked and self.route.has_recovery and not self.route.on_recovery
    action: recover
  - id: wait-for-priority-robot
    description: Hold outside the shared zone while a higher-priority robot is in or approaching it.
    when: self.zone.approaching and not self.has_priority and (other.zone.inside or other.zone.approaching)
    action: wait
    hold_until: not other.zone.inside and not other.zone.approaching
  - id: yield-predicted-collision
    description: Stop in place while the projection predicts closing within d_min of a higher-priority robot.
    when: projection.robot_conflict and not self.has_priority
    action: yield
  - id: proceed
    description: Nothing stands in the way, so follow the active waypoint sequence.
    when: not self.at_goal
    action: proceed
default_action: yield
