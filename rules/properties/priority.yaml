# Properties of prioritised coordination, proven by `sa-rules verify RULES --properties
# priority`: fixed_priority holds them; situation_aware, whose priority is by score and by the
# zone's admission, not by index, fails the first (docs/verify.md).
description: What fixed priority is for.
properties:
  - id: priority-robot-never-waits
    description: Robot 1, the priority robot, never waits or yields for the other short of its goal.
    when: self.index == 1 and not self.at_goal
    never: [wait, yield]
  - id: one-has-priority
    description: Of two robots exactly one has priority (from the relations between the two views).
    pair: true
    exactly_one: self.has_priority
