# yaml-language-server: $schema=../../schemas/scenario.schema.json
# sampled by: sa-rules generate warehouse --n 30 (sample 27)
name: rmf_five_robots
title: Five robots on a warehouse grid of twelve crossings (open-rmf/rmf 373)
description: >
  Sample 27 of the warehouse family at seed 0: five robots enter the grid at cross-aisle ends
  and leave it at aisle ends, through twelve crossings (each a shared zone, one robot at a
  time), as in the Open-RMF report of five robots with random tasks, three of them stuck on
  the road replanning in a loop.
workspace:
  x_m: [0.0, 11.0]
  y_m: [0.0, 8.4]
timeout_s: 400
d_min_m: 0.5
horizon_s: 1.5
zones:
- id: z1
  center: [1.6, 1.6]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z2
  center: [4.2, 1.6]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z3
  center: [6.8, 1.6]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z4
  center: [9.4, 1.6]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z5
  center: [1.6, 4.2]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z6
  center: [4.2, 4.2]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z7
  center: [6.8, 4.2]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z8
  center: [9.4, 4.2]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z9
  center: [1.6, 6.8]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z10
  center: [4.2, 6.8]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z11
  center: [6.8, 6.8]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
- id: z12
  center: [9.4, 6.8]
  length_m: 1.4
  width_m: 1.4
  approach_m: 1.0
obstacles:
- center: [2.9, 2.9]
  length_m: 1.2
  width_m: 1.2
- center: [5.5, 2.9]
  length_m: 1.2
  width_m: 1.2
- center: [8.1, 2.9]
  length_m: 1.2
  width_m: 1.2
- center: [2.9, 5.5]
  length_m: 1.2
  width_m: 1.2
- center: [5.5, 5.5]
  length_m: 1.2
  width_m: 1.2
- center: [8.1, 5.5]
  length_m: 1.2
  width_m: 1.2
robots:
- id: r1
  start: {x_m: 10.6, y_m: 1.9, heading_deg: 180}
  goal: [9.1, 0.4]
  waypoints:
  - [9.1, 1.9]
  - [9.1, 0.4]
  load: 0
  arm: safe_locomotion
  urgency: 0.8419
- id: r2
  start: {x_m: 0.4, y_m: 3.9, heading_deg: 0}
  goal: [1.9, 8.0]
  waypoints:
  - [1.9, 3.9]
  - [1.9, 8.0]
  load: 1
  arm: loaded_transport
  urgency: 0.304
- id: r3
  start: {x_m: 10.6, y_m: 4.5, heading_deg: 180}
  goal: [1.3, 0.4]
  waypoints:
  - [1.3, 4.5]
  - [1.3, 0.4]
  load: 1
  arm: loaded_transport
  urgency: 0.5943
- id: r4
  start: {x_m: 0.4, y_m: 6.5, heading_deg: 0}
  goal: [4.5, 8.0]
  waypoints:
  - [4.5, 6.5]
  - [4.5, 8.0]
  load: 1
  arm: loaded_transport
  urgency: 0.8683
- id: r5
  start: {x_m: 10.6, y_m: 7.1, heading_deg: 180}
  goal: [3.9, 0.4]
  waypoints:
  - [3.9, 7.1]
  - [3.9, 0.4]
  load: 0
  arm: safe_locomotion
  urgency: 0.5836
