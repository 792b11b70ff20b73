# Properties of situation-aware locomotion, proven by `sa-rules verify RULES --properties
# zone_safety` of any rule set: situation_aware holds them all; the baselines, which read
# neither the zone's admission, the arm nor the deadlocks, fail them (docs/verify.md).
description: What the situation-aware rules are for, single robot and pairs.
properties:
  - id: zone-exclusion
    description: A robot approaching the shared zone that the zone has not admitted never proceeds.
    when: self.zone.approaching and not self.zone.admitted
    never: [proceed]
  - id: sensing-never-drives
    description: >
      A robot whose arm is in sensing posture never drives (proceed, recover, back off), short
      of its goal: at the goal the sensing hold does not apply, and a robot at its goal in a
      deadlock still backs off.
    when: self.arm == 'sensing' and not self.at_goal
    never: [proceed, recover, back_off]
  - id: deadlock-gives-way
    description: >
      In a deadlock the member chosen to give way (the lowest-ranked one) gives way: it backs
      off, or takes its recovery path when its route is blocked (that rule comes first); a
      sensing arm keeps it still instead.
    when: self.in_deadlock and self.rank == deadlock.lowest_rank and self.arm != 'sensing'
    always: [back_off, recover]
  - id: no-mutual-proceed
    description: Two robots that each predict a collision with the other are never both told to proceed.
    pair: true
    when: projection.robot_conflict
    when_other: projection.robot_conflict
    never_both: [proceed]
