# yaml-language-server: $schema=../../schemas/scenario.schema.json
name: corridor_two_zones
title: One-lane corridor of two zones, robots entering from both ends
description: >
  A 3 m one-lane corridor (0.8 m wide: two robots cannot pass in it) joins a west room and an
  east room. Its two halves are shared zones, west and east, that touch. r1 crosses west to
  east, r2 east to west, both reaching the corridor at the same time. Admitted to the half in
  front of it alone, each robot enters its half and they meet head-on in the middle, where
  neither can go on: the deadlock Open-RMF users report on a single lane. No robot has a
  waiting point drawn: each waits on its route before the corridor, clear of the other's route.
workspace: {x_m: [0.0, 8.0], y_m: [0.0, 4.0]}
timeout_s: 90
d_min_m: 0.5
horizon_s: 1.5
zones:
  - {id: west, center: [3.25, 2.0], length_m: 1.5, width_m: 0.8, approach_m: 1.0}
  - {id: east, center: [4.75, 2.0], length_m: 1.5, width_m: 0.8, approach_m: 1.0}
obstacles:
  - {center: [4.0, 3.2], length_m: 3.0, width_m: 1.6}
  - {center: [4.0, 0.8], length_m: 3.0, width_m: 1.6}
robots:
  - id: r1
    start: {x_m: 0.5, y_m: 1.0, heading_deg: 30}
    goal: [7.5, 3.0]
    waypoints: [[2.2, 2.0], [5.8, 2.0], [7.5, 3.0]]
  - id: r2
    start: {x_m: 7.5, y_m: 1.0, heading_deg: 150}
    goal: [0.5, 3.0]
    waypoints: [[5.8, 2.0], [2.2, 2.0], [0.5, 3.0]]
