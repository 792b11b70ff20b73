# yaml-language-server: $schema=../../schemas/family.schema.json
family: aisle
title: A one-lane aisle, a station inside or beyond it
description: >
  S1 generalised. A one-robot-at-a-time aisle (the shared zone) runs along the cell. One robot,
  usually loaded, drives through it east to west on the south lane; the other drives in from
  the west on the north lane to a station that lies inside the aisle or beyond its far end.
  Each robot has a waiting point before its end of the aisle, on its lane or in a passing bay
  beside it. Lengths, lanes, loads and urgencies vary.
let:
  length: uniform(2.4, 2.8)
  width: uniform(0.9, 1.1)
  cy: uniform(1.8, 2.2)
  lane: uniform(0.25, 0.32)
  west: 2.0 - length / 2
  east: 2.0 + length / 2
  inside_station: choice([True, False])
  station_x: "uniform(east - 0.6, east - 0.2) if inside_station else uniform(east + 0.25, 3.7)"
  x1: uniform(0.25, west - 0.1)
  x2: uniform(east + 0.1, 3.75)
  bay1: choice([0.0, 0.3])
  bay2: choice([0.0, 0.3])
  load2: choice([1, 1, 1, 0])
scenario:
  timeout_s: 60
  d_min_m: 0.5
  horizon_s: 1.5
  zone: {center: [2.0, cy], length_m: length, width_m: width, approach_m: 1.0}
robots:
  - id: r1
    start: {x_m: x1, y_m: cy + lane, heading_deg: 0}
    goal: [station_x, cy + lane]
    waypoints: [[station_x, cy + lane]]
    waiting_point: [x1 + 0.12, cy + lane + bay1]
    load: 0
    arm: safe_locomotion
    urgency: uniform(0.2, 0.8)
  - id: r2
    start: {x_m: x2, y_m: cy - lane, heading_deg: 180}
    goal: [0.3, cy - lane]
    waypoints: [[0.3, cy - lane]]
    waiting_point: [x2 - 0.12, cy - lane - bay2]
    load: load2
    arm: "'loaded_transport' if load2 == 1 else 'safe_locomotion'"
    urgency: uniform(0.2, 0.8)
