# yaml-language-server: $schema=../../schemas/family.schema.json
family: corridor
title: Head-on through a narrow corridor with passing bays
description: >
  Two robots meet head-on: each drives through a narrow corridor (the shared zone, one robot
  at a time) from its own end, then turns off to a goal beside the far end. Each has a passing
  bay beside its entrance to wait in, on the side away from the other robot's exit. Corridor
  length, width and place and the robots' start offsets vary.
let:
  cx: uniform(2.3, 2.7)
  cy: uniform(1.8, 2.2)
  length: uniform(1.4, 2.2)
  width: uniform(0.5, 0.7)
  west: cx - length / 2
  east: cx + length / 2
  bay: uniform(0.6, 0.75)
scenario:
  workspace: {x_m: [0.0, 5.0], y_m: [0.0, 4.0]}
  timeout_s: 70
  d_min_m: 0.5
  horizon_s: 1.5
  zone: {center: [cx, cy], length_m: length, width_m: width, approach_m: 1.0}
robots:
  - id: r1
    start: {x_m: 'uniform(0.25, 0.6)', y_m: cy, heading_deg: 0}
    goal: [4.5, cy - 0.8]
    waypoints: [[west - 0.2, cy], [east + 0.2, cy], [4.5, cy - 0.8]]
    waiting_point: [west - 0.4, cy - bay]
    urgency: uniform(0.2, 0.8)
  - id: r2
    start: {x_m: 'uniform(4.4, 4.75)', y_m: cy, heading_deg: 180}
    goal: [0.5, cy + 0.8]
    waypoints: [[east + 0.2, cy], [west - 0.2, cy], [0.5, cy + 0.8]]
    waiting_point: [east + 0.4, cy + bay]
    urgency: uniform(0.2, 0.8)
