# yaml-language-server: $schema=../../schemas/family.schema.json
family: blocked
title: An obstacle on one robot's lane, with or without a recovery path
description: >
  S3 generalised. Two robots drive along two lanes; a pallet (an obstacle box of random size
  and place) stands on the south lane. Most layouts give the south robot a recovery path that
  bends north around the pallet through a central passage (the shared zone); one in five gives
  none, so the south robot needs a planned detour (sa_rules.planning), which the oracle and
  the rules both take. The north robot drives either way.
let:
  ob_x: uniform(1.7, 2.3)
  ob_len: uniform(0.4, 0.6)
  ob_wid: uniform(0.6, 0.9)
  south: uniform(0.7, 0.9)
  north: uniform(3.1, 3.4)
  detour: south + ob_wid / 2 + 0.6 + uniform(0.0, 0.2)
  has_recovery: choice([True, True, True, True, False])
  north_dir: choice([1, -1])
scenario:
  timeout_s: 70
  d_min_m: 0.5
  horizon_s: 1.5
  zone: {center: [ob_x, detour], length_m: 'uniform(1.0, 1.4)', width_m: 0.6, approach_m: 1.0}
  obstacles:
    - {center: [ob_x, south], length_m: ob_len, width_m: ob_wid}
robots:
  - id: r1
    start: {x_m: "2.0 - 1.6 * north_dir", y_m: north, heading_deg: "0 if north_dir == 1 else 180"}
    goal: ["2.0 + 1.6 * north_dir", north]
    waypoints: [["2.0 + 1.6 * north_dir", north]]
    waiting_point: ["2.0 - 1.4 * north_dir", north]
    urgency: uniform(0.2, 0.8)
  - id: r2
    start: {x_m: 'uniform(0.3, 0.5)', y_m: south, heading_deg: 0}
    goal: [3.6, south]
    waypoints: [[3.6, south]]
    waiting_point: [0.6, south]
    recovery_path: "[[ob_x - 0.9, south], [ob_x - 0.5, detour], [ob_x + 0.5, detour], [ob_x + 0.9, south], [3.6, south]] if has_recovery else None"
    urgency: uniform(0.2, 0.8)
