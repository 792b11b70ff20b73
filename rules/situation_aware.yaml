# yaml-language-server: $schema=../schemas/rules.schema.json
name: situation_aware
description: >
  Situation-aware locomotion: priority from load, urgency, distance to the shared zone and
  predicted conflicts; a robot whose route is blocked by an obstacle takes its recovery path;
  the shared zone admits one robot at a time, the next by priority, and the others wait outside
  it; a robot stops for a predicted collision with a higher-priority robot or with one standing
  in its way; in a deadlock the member chosen to give way backs off; the arm in sensing posture
  keeps the base still.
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
  - id: back-off-from-deadlock
    description: >
      In a deadlock (robots held in a cycle, each by the next, or no progress for the deadlock
      time) the member chosen to give way (the lowest-priority one; a robot admitted to the zone
      inherits the priority of the robots waiting for it) backs away from the robots it holds
      up, until none is held by it.
    when: self.in_deadlock and self.rank == deadlock.lowest_rank
    action: back_off
    hold_until: self.blocking == 0
  - id: wait-for-priority-robot
    description: Hold outside the shared zone until it admits this robot (one at a time, the next by priority).
    when: self.zone.approaching and not self.zone.admitted
    action: wait
    hold_until: self.zone.admitted
  - id: yield-predicted-collision
    description: >
      Stop in place while the projection predicts closing within d_min of a higher-priority
      robot, of one that is done with the zone (while this one still has to cross it) or of one
      the zone has admitted (while this one it has not: the robot holding the zone inherits the
      priority of those waiting for it), or of where any robot stands now.
    when: >
      (projection.robot_conflict
       and (other.rank < self.rank or (self.zone.on_route and not other.zone.on_route)
            or (other.zone.admitted and not self.zone.admitted)))
      or projection.standing_conflict
    action: yield
  - id: proceed
    description: Nothing stands in the way, so follow the active waypoint sequence.
    when: not self.at_goal
    action: proceed
default_action: yield
