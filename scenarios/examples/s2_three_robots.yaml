# yaml-language-server: $schema=../../schemas/scenario.schema.json
name: s2_three_robots
title: S2 intersection with a third robot on the diagonal
description: >
  The S2 intersection (r1 west to east, r2 south to north, both reaching the 1 m × 1 m zone at
  the same time) with a third robot, r3, crossing it on the diagonal from the south-west
  corner to the north-east one. Issue 11's example: before the liveness work every shipped rule
  set ran into the timeout here.
timeout_s: 80
d_min_m: 0.5
horizon_s: 1.5
zone: {center: [2.0, 2.0], length_m: 1.0, width_m: 1.0, approach_m: 1.0}
robots:
  - id: r1
    start: {x_m: 0.4, y_m: 2.0, heading_deg: 0}
    goal: [3.6, 2.0]
    waypoints: [[3.6, 2.0]]
    waiting_point: [0.9, 2.0]
  - id: r2
    start: {x_m: 2.0, y_m: 0.4, heading_deg: 90}
    goal: [2.0, 3.6]
    waypoints: [[2.0, 3.6]]
    waiting_point: [2.0, 0.9]
  - id: r3
    start: {x_m: 0.6, y_m: 0.6, heading_deg: 45}
    goal: [3.4, 3.4]
    waypoints: [[2.0, 2.0], [3.4, 3.4]]
    waiting_point: [1.2, 1.2]
