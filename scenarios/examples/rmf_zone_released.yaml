# yaml-language-server: $schema=../../schemas/scenario.schema.json
name: rmf_zone_released
title: A zone is free the tick its robot leaves it (open-rmf/rmf_ros2 448)
description: >
  Two crossings on one aisle, each a shared zone. r1 drives through the first and parks just
  past it, out of the way; r2, waiting for that crossing from the cross-aisle, is admitted the
  tick r1 has left it, and r3 behind r1 uses the second crossing meanwhile. No zone is held by
  a robot that is not in it or about to enter it: occupancy comes from poses every tick, as in
  the Open-RMF report of a mutex still held after its robot left.
workspace: {x_m: [0.0, 8.0], y_m: [0.0, 4.0]}
timeout_s: 80
d_min_m: 0.5
horizon_s: 1.5
zones:
  - {id: first, center: [2.5, 2.0], length_m: 1.0, width_m: 1.0, approach_m: 1.0}
  - {id: second, center: [5.5, 2.0], length_m: 1.0, width_m: 1.0, approach_m: 1.0}
robots:
  - id: r1
    start: {x_m: 0.4, y_m: 2.0, heading_deg: 0}
    goal: [3.6, 2.8]
    waypoints: [[3.4, 2.0], [3.6, 2.8]]
  - id: r2
    start: {x_m: 2.5, y_m: 0.4, heading_deg: 90}
    goal: [2.5, 3.6]
    waypoints: [[2.5, 3.6]]
  - id: r3
    start: {x_m: 7.6, y_m: 2.0, heading_deg: 180}
    goal: [4.4, 1.0]
    waypoints: [[4.6, 2.0], [4.4, 1.0]]
