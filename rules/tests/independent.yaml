# Rule tests for rules/independent.yaml: run with `sa-rules test rules/tests`.
rules: ../independent.yaml
cases:
  - name: drives its default path whatever the other robot does
    given: {other.zone.inside: true, other.loaded: true, projection.robot_conflict: true}
    expect: {action: proceed, rule: follow-default-path}
  - name: at the goal nothing fires and the robot stays
    given: {self.at_goal: true}
    expect: {action: yield, rule: null}
