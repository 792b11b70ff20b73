# yaml-language-server: $schema=../schemas/scenario.schema.json
name: s1_loaded_priority
title: S1 loaded priority
description: >
  A 1 m wide aisle (the shared zone, one robot at a time) runs along the middle of the cell.
  Robot r2 carries a load (arm in loaded_transport) through the aisle from east to west.
  Robot r1, unloaded, drives into the aisle from the west to an inspection station at its far
  end, inside the zone. The lanes are 0.6 m apart, so the robots can pass each other without
  breaking d_min, but not without breaking the one-at-a-time rule of the aisle.
timeout_s: 55
d_min_m: 0.5
horizon_s: 1.5
zone: {center: [2.0, 2.0], length_m: 3.0, width_m: 1.0, approach_m: 1.0}
obstacles: []
robots:
  - id: r1
    start: {x_m: 0.25, y_m: 2.3, heading_deg: 0}
    goal: [3.3, 2.3]
    waypoints: [[3.3, 2.3]]
    waiting_point: [0.4, 2.3]
    load: 0
    arm: safe_locomotion
    urgency: 0.5
  - id: r2
    start: {x_m: 3.8, y_m: 1.7, heading_deg: 180}
    goal: [0.25, 1.7]
    waypoints: [[0.25, 1.7]]
    waiting_point: [3.6, 1.7]
    load: 1
    arm: loaded_transport
    urgency: 0.5
