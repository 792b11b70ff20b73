# yaml-language-server: $schema=../../schemas/scenario.schema.json
name: rmf_place_swap
title: Two robots swap places through one doorway (open-rmf/rmf_ros2 503)
description: >
  Two rooms joined by a 1 m doorway, a shared zone. r1 stands in the west room where r2 must
  go, r2 in the east room where r1 must go: each robot's goal is the other's start, as in the
  Open-RMF report of two robots swapping places on a patrol that deadlock. One swap (a patrol
  of many is a shift).
workspace: {x_m: [0.0, 8.0], y_m: [0.0, 4.0]}
timeout_s: 90
d_min_m: 0.5
horizon_s: 1.5
zones:
  - {id: door, center: [4.0, 2.0], length_m: 0.8, width_m: 1.0, approach_m: 1.0}
obstacles:
  - {center: [4.0, 0.75], length_m: 0.2, width_m: 1.5}
  - {center: [4.0, 3.25], length_m: 0.2, width_m: 1.5}
robots:
  - id: r1
    start: {x_m: 2.0, y_m: 2.0, heading_deg: 0}
    goal: [6.0, 2.0]
    waypoints: [[3.0, 2.0], [5.0, 2.0], [6.0, 2.0]]
  - id: r2
    start: {x_m: 6.0, y_m: 2.0, heading_deg: 180}
    goal: [2.0, 2.0]
    waypoints: [[5.0, 2.0], [3.0, 2.0], [2.0, 2.0]]
