# yaml-language-server: $schema=../../schemas/scenario.schema.json
name: rmf_intersection_standoff
title: Two robots reach one warehouse crossing at once (open-rmf/rmf 356)
description: >
  Two aisles cross between four shelves; the crossing is a shared zone. r1 comes along the
  east-west aisle and r2 along the north-south one, both reaching the crossing at the same
  time, as in the Open-RMF report of two robots waiting for each other for 2.5 minutes, each
  for the other to pass first. Neither has a waiting point drawn.
workspace: {x_m: [0.0, 6.0], y_m: [0.0, 6.0]}
timeout_s: 60
d_min_m: 0.5
horizon_s: 1.5
zones:
  - {id: crossing, center: [3.0, 3.0], length_m: 1.4, width_m: 1.4, approach_m: 1.0}
obstacles:
  - {center: [1.15, 1.15], length_m: 2.3, width_m: 2.3}
  - {center: [4.85, 1.15], length_m: 2.3, width_m: 2.3}
  - {center: [1.15, 4.85], length_m: 2.3, width_m: 2.3}
  - {center: [4.85, 4.85], length_m: 2.3, width_m: 2.3}
robots:
  - id: r1
    start: {x_m: 0.4, y_m: 2.7, heading_deg: 0}
    goal: [5.6, 2.7]
    waypoints: [[5.6, 2.7]]
  - id: r2
    start: {x_m: 3.3, y_m: 0.4, heading_deg: 90}
    goal: [3.3, 5.6]
    waypoints: [[3.3, 5.6]]
