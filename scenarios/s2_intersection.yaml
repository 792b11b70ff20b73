# yaml-language-server: $schema=../schemas/scenario.schema.json
name: s2_intersection
title: S2 intersection
description: >
  Two unloaded robots cross the cell on perpendicular routes, r1 west to east and r2 south to
  north, through a 1 m × 1 m shared intersection at the centre. Both reach it at the same time.
timeout_s: 50
d_min_m: 0.5
horizon_s: 1.5
zone: {center: [2.0, 2.0], length_m: 1.0, width_m: 1.0, approach_m: 1.0}
obstacles: []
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
