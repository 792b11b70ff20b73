# yaml-language-server: $schema=../schemas/rules.schema.json
name: independent
description: >
  Decoupled navigation: each robot follows its default waypoint sequence toward its goal and
  ignores load, arm state, the shared zone and the other robot. Only the safety filter, which
  no rule set can switch off, keeps the robots apart.
priority:
  weights: {alpha: 0.0, beta: 0.0, gamma: 0.0, delta: 0.0}
rules:
  - id: follow-default-path
    description: Drive the default waypoint sequence until the goal is reached.
    when: not self.at_goal
    action: proceed
default_action: yield
