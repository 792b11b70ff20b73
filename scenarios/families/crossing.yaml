# yaml-language-server: $schema=../../schemas/family.schema.json
family: crossing
title: Two routes crossing through a shared zone
description: >
  Two robots cross the cell on straight routes through a square shared zone near the centre,
  at a random crossing angle, from random distances (so they arrive at random offsets), with
  random loads (a loaded robot's arm is in loaded_transport) and urgencies. Each waits, when it
  must, at a point before the zone far enough from the other route to let it pass (d_min).
let:
  cx: uniform(1.8, 2.2)
  cy: uniform(1.8, 2.2)
  size: uniform(0.8, 1.2)
  bearing0: uniform(0, 360)
  angle: uniform(50, 130)
  wait_d: max(0.15, 0.75 / sin(angle) - size / 2)
scenario:
  timeout_s: 50
  d_min_m: 0.5
  horizon_s: 1.5
  zone: {center: [cx, cy], length_m: size, width_m: size, approach_m: 1.0}
robots:
  count: 2
  let:
    bearing: bearing0 + i * angle
    start: polar([cx, cy], uniform(1.3, 1.7), bearing)
    goal: polar([cx, cy], uniform(1.2, 1.6), bearing + 180)
    load: choice([0, 0, 1])
  each:
    start: {x_m: 'start[0]', y_m: 'start[1]', heading_deg: 'heading(start, [cx, cy])'}
    goal: goal
    waypoints: [[cx, cy], goal]
    waiting_point: before_zone(start, [cx, cy], wait_d)
    load: load
    arm: "'loaded_transport' if load == 1 else 'safe_locomotion'"
    urgency: uniform(0, 1)
