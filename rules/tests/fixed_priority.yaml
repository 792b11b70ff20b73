# Rule tests for rules/fixed_priority.yaml: run with `sa-rules test rules/tests`.
rules: ../fixed_priority.yaml
cases:
  - name: robot 1 proceeds even into a predicted conflict
    given: {self.index: 1, other.index: 2, projection.robot_conflict: true, other.zone.inside: true}
    expect: {action: proceed, rule: robot1-has-priority}
  - name: robot 2 keeps waiting while robot 1 is still inside the zone
    held: wait-outside-zone
    given: {self.index: 2, other.index: 1, other.zone.inside: true}
    expect: {action: wait, rule: wait-outside-zone, carried: true}
  - name: robot 2 is released once robot 1 has cleared the zone
    held: wait-outside-zone
    given: {self.index: 2, other.index: 1, self.zone.approaching: true}
    expect: {action: proceed, rule: follow-default-path}
  - name: a loaded robot 2 still yields to robot 1 (load is ignored)
    given: {self.index: 2, other.index: 1, self.loaded: true, self.load: 1, projection.robot_conflict: true}
    expect: {action: yield, rule: yield-predicted-conflict}
  - name: at the goal robot 2 stays
    given: {self.index: 2, other.index: 1, self.at_goal: true}
    expect: {action: yield, rule: null}
tables:
  - name: robot 2 approaching the zone
    given: {self.index: 2, other.index: 1, self.zone.approaching: true}
    columns: [other.zone.inside, other.zone.approaching, action, rule]
    rows:
      - [true, false, wait, wait-outside-zone]
      - [false, true, wait, wait-outside-zone]
      - [false, false, proceed, follow-default-path]
  - name: robot 2 on a blocked route keeps the default path (no recovery rule)
    given: {self.index: 2, other.index: 1, self.route.blocked: true, self.route.has_recovery: true}
    columns: [projection.obstacle_conflict, action, rule]
    rows:
      - [false, proceed, follow-default-path]
      - [true, proceed, follow-default-path]
