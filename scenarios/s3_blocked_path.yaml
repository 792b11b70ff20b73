# yaml-language-server: $schema=../schemas/scenario.schema.json
name: s3_blocked_path
title: S3 blocked path
description: >
  r1 drives along the north lane, r2 along the south lane. A pallet (obstacle box) stands on
  r2's default route; a recovery path bends north around it through the central passage
  (the shared zone), which r1's route does not use.
timeout_s: 70
d_min_m: 0.5
horizon_s: 1.5
zone: {center: [2.0, 2.0], length_m: 1.2, width_m: 0.6, approach_m: 1.0}
obstacles:
  - {center: [2.0, 0.8], length_m: 0.5, width_m: 0.8}
robots:
  - id: r1
    start: {x_m: 0.4, y_m: 3.3, heading_deg: 0}
    goal: [3.6, 3.3]
    waypoints: [[3.6, 3.3]]
    waiting_point: [0.6, 3.3]
  - id: r2
    start: {x_m: 0.4, y_m: 0.8, heading_deg: 0}
    goal: [3.6, 0.8]
    waypoints: [[3.6, 0.8]]
    waiting_point: [0.6, 0.8]
    recovery_path: [[1.1, 0.8], [1.5, 1.8], [2.5, 1.8], [2.9, 0.8], [3.6, 0.8]]
