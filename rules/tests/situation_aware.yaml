# Rule tests for rules/situation_aware.yaml: run with `sa-rules test rules/tests`.
rules: ../situation_aware.yaml
cases:
  - name: the arm in sensing posture keeps the base still
    given: {self.arm: sensing, self.has_priority: true}
    expect: {action: yield, rule: hold-while-sensing}
  - name: an obstacle on the default route switches to the recovery path
    given: {self.route.blocked: true, self.route.has_recovery: true}
    expect: {action: recover, rule: recover-blocked-route}
  - name: without a recovery path a blocked robot proceeds (the safety filter will hold it)
    given: {self.route.blocked: true, self.route.has_recovery: false}
    expect: {action: proceed, rule: proceed}
  - name: the robot the zone has not admitted waits outside it (S1, S2)
    given: {self.zone.approaching: true, self.queue_position: 1}
    expect: {action: wait, rule: wait-for-priority-robot}
  - name: a waiting robot keeps waiting until the zone admits it
    held: wait-for-priority-robot
    given: {self.zone.approaching: false}
    expect: {action: wait, rule: wait-for-priority-robot, carried: true}
  - name: the waiting robot is released when the zone admits it
    held: wait-for-priority-robot
    given: {self.zone.approaching: true, self.zone.admitted: true}
    expect: {action: proceed, rule: proceed}
  - name: the robot the zone admits does not wait
    given: {self.zone.approaching: true, self.zone.admitted: true, other.zone.approaching: true}
    expect: {action: proceed, rule: proceed}
  - name: the lower-ranked robot yields to a predicted collision
    given: {projection.robot_conflict: true, self.rank: 2, other.rank: 1}
    expect: {action: yield, rule: yield-predicted-collision}
  - name: the higher-ranked robot goes on
    given: {projection.robot_conflict: true, self.rank: 1, other.rank: 2}
    expect: {action: proceed, rule: proceed}
  - name: a robot the zone has not admitted yields to one it has, whatever their ranks
    given: {projection.robot_conflict: true, self.rank: 1, other.rank: 2, other.zone.admitted: true}
    expect: {action: yield, rule: yield-predicted-collision}
  - name: any robot yields to one standing in its way
    given: {projection.standing_conflict: true, self.rank: 1, other.rank: 2}
    expect: {action: yield, rule: yield-predicted-collision}
  - name: in a deadlock the member chosen to give way backs off (three-robot crossing)
    given: {self.in_deadlock: true, deadlock.members: 2, self.rank: 3, deadlock.lowest_rank: 3}
    expect: {action: back_off, rule: back-off-from-deadlock}
  - name: the other members of the deadlock stay where they are
    given: {self.in_deadlock: true, deadlock.members: 2, self.rank: 1, deadlock.lowest_rank: 3, projection.standing_conflict: true}
    expect: {action: yield, rule: yield-predicted-collision}
  - name: backing off goes on while a robot is held by this one
    held: back-off-from-deadlock
    given: {self.blocking: 1}
    expect: {action: back_off, rule: back-off-from-deadlock, carried: true}
  - name: backing off ends when no robot is held by it
    held: back-off-from-deadlock
    given: {self.blocking: 0, self.zone.approaching: true}
    expect: {action: wait, rule: wait-for-priority-robot}
  - name: at the goal nothing fires and the robot stays
    given: {self.at_goal: true}
    expect: {action: yield, rule: null}
tables:
  - name: who waits at the zone
    given: {self.zone.approaching: true, other.zone.approaching: true}
    columns: [self.zone.admitted, self.queue_position, self.loaded, action, rule]
    rows:
      - [false, 1, false, wait, wait-for-priority-robot]
      - [true, 0, true, proceed, proceed]
      - [false, 2, true, wait, wait-for-priority-robot]
