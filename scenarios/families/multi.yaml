# yaml-language-server: $schema=../../schemas/family.schema.json
family: multi
title: Three or four robots through one shared zone
description: >
  Three or four robots start on an outer ring around a square shared zone at the centre of a
  5 m × 5 m cell, spread around it with random jitter, and cross it to goals on an inner ring
  a little to the side of straight across (so no robot's goal is another's start). Random
  loads and urgencies; each waits, when it must, on its route before the zone.
let:
  size: uniform(0.8, 1.0)
  bearing0: uniform(0, 360)
  n_robots: randint(3, 4)
  wait_d: uniform(0.35, 0.5)
scenario:
  workspace: {x_m: [0.0, 5.0], y_m: [0.0, 5.0]}
  timeout_s: 100
  d_min_m: 0.5
  horizon_s: 1.5
  zone: {center: [2.5, 2.5], length_m: size, width_m: size, approach_m: 1.0}
robots:
  count: n_robots
  let:
    bearing: bearing0 + i * 360 / n + uniform(-15, 15)
    start: polar([2.5, 2.5], uniform(1.9, 2.2), bearing)
    goal: polar([2.5, 2.5], uniform(1.4, 1.8), bearing + 180 + uniform(15, 35))
    load: choice([0, 0, 1])
  each:
    start: {x_m: 'start[0]', y_m: 'start[1]', heading_deg: 'heading(start, [2.5, 2.5])'}
    goal: goal
    waypoints: [[2.5, 2.5], goal]
    waiting_point: before_zone(start, [2.5, 2.5], wait_d)
    load: load
    arm: "'loaded_transport' if load == 1 else 'safe_locomotion'"
    urgency: uniform(0, 1)
