# yaml-language-server: $schema=../../schemas/scenario.schema.json
name: lab
title: Two cobots, two benches and a shared passage through a wall
description: >
  A 6 m × 4 m lab split by a wall with one 1 m passage, the shared zone (one robot at a time).
  Each cobot works a cycle between the two benches: at its pick bench it senses the parts
  (arm out, sensing), then picks one (the arm still out), carries it loaded through the
  passage and places it at the other bench, and drives round back to its pick bench. Robot
  r1 carries west to east, r2 east to west, so they meet at the passage, one loaded and one
  not, again and again. Traffic keeps right through the passage and circles each room the
  same way, so a robot waiting for the passage stands clear of the one leaving it.
timeout_s: 60
d_min_m: 0.5
horizon_s: 1.5
workspace: {x_m: [0.0, 6.0], y_m: [0.0, 4.0]}
zones:
  - {id: passage, center: [3.0, 2.0], length_m: 1.6, width_m: 1.0, approach_m: 1.0}
obstacles:
  - {center: [3.0, 0.75], length_m: 0.2, width_m: 1.5}
  - {center: [3.0, 3.25], length_m: 0.2, width_m: 1.5}
stations:
  - {id: a_scan, at: [0.8, 0.7], phase: sensing, dwell_s: 6}
  - {id: a_pick, at: [1.6, 0.7], phase: pick, dwell_s: {uniform: [4, 8]}}
  - {id: a_place, at: [1.2, 3.3], phase: place, dwell_s: 5}
  - {id: b_scan, at: [5.2, 3.3], phase: sensing, dwell_s: 6}
  - {id: b_pick, at: [4.4, 3.3], phase: pick, dwell_s: {uniform: [4, 8]}}
  - {id: b_place, at: [4.8, 0.7], phase: place, dwell_s: 5}
depots:
  - {at: [1.1, 2.0], heading_deg: 270}
  - {at: [4.9, 2.0], heading_deg: 90}
lanes:
  nodes:
    east_in: [2.0, 1.8]
    east_out: [4.0, 1.8]
    west_in: [4.0, 2.2]
    west_out: [2.0, 2.2]
    w_north: [1.6, 2.8]
    w_wall_n: [0.5, 2.8]
    w_wall_s: [0.5, 1.2]
    w_south: [1.6, 1.2]
    e_south: [4.4, 1.2]
    e_wall_s: [5.5, 1.2]
    e_wall_n: [5.5, 2.8]
    e_north: [4.4, 2.8]
  edges:
    # the passage, one lane each way
    - [east_in, east_out]
    - [west_in, west_out]
    # the west room, anticlockwise: out of the passage north, down the wall, back in south
    - [west_out, w_north]
    - [w_north, w_wall_n]
    - [w_wall_n, w_wall_s]
    - [w_wall_s, w_south]
    - [w_south, east_in]
    - [w_wall_s, a_scan]
    - [a_scan, a_pick]
    - [a_pick, w_south]
    - [w_north, depot1]
    - [depot1, w_wall_s]
    # the east room, the same way round
    - [east_out, e_south]
    - [e_south, e_wall_s]
    - [e_wall_s, e_wall_n]
    - [e_wall_n, e_north]
    - [e_north, west_in]
    - [e_wall_n, b_scan]
    - [b_scan, b_pick]
    - [b_pick, e_north]
    - [e_south, depot2]
    - [depot2, e_wall_n]
  two_way:
    - [a_place, w_north]
    - [b_place, e_south]
tasks:
  fixed:
    r1: [[a_scan, a_pick, b_place]]
    r2: [[b_scan, b_pick, a_place]]
