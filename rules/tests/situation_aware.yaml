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
  - name: the unloaded robot waits while the loaded one uses the aisle (S1)
    given: {self.zone.approaching: true, self.has_priority: false, other.loaded: true, other.zone.inside: true}
    expect: {action: wait, rule: wait-for-priority-robot}
  - name: a waiting robot keeps waiting while the other is still approaching
    held: wait-for-priority-robot
    given: {self.zone.approaching: false, other.zone.approaching: true}
    expect: {action: wait, rule: wait-for-priority-robot, carried: true}
  - name: the waiting robot is released when the other has cleared the zone
    held: wait-for-priority-robot
    given: {self.zone.approaching: true}
    expect: {action: proceed, rule: proceed}
  - name: the robot with priority does not wait
    given: {self.zone.approaching: true, self.has_priority: true, other.zone.approaching: true}
    expect: {action: proceed, rule: proceed}
  - name: the lower-priority robot yields to a predicted collision
    given: {projection.robot_conflict: true, self.has_priority: false}
    expect: {action: yield, rule: yield-predicted-collision}
  - name: at the goal nothing fires and the robot stays
    given: {self.at_goal: true}
    expect: {action: yield, rule: null}
tables:
  - name: who waits at the zone
    given: {self.zone.approaching: true, other.zone.approaching: true}
    columns: [self.has_priority, self.loaded, other.loaded, action, rule]
    rows:
      - [false, false, true, wait, wait-for-priority-robot]
      - [true, true, false, proceed, proceed]
      - [false, false, false, wait, wait-for-priority-robot]
