# yaml-language-server: $schema=../../schemas/family.schema.json
family: doors
title: Two or three rooms in a row, joined by doorways that are shared zones
description: >
  Two or three 4 m × 4 m rooms side by side, each wall between two rooms with one 1 m doorway
  at a random height. Each doorway is a shared zone (one robot at a time): two robots cannot
  pass in it. Each room has three stations 1.2 m apart in a column away from its doorways;
  three to six robots start at distinct stations and go to the same station of another room
  (every robot the same number of rooms on, around the row), straight through the doorways in
  between (1 m before and after each). Random loads and urgencies; each robot waits for a
  doorway on its route before it.
let:
  rooms: randint(2, 3)
  room: 4.0
  wall: 0.2
  door: 1.0
  door_y0: uniform(1.0, 3.0)
  door_y1: uniform(1.0, 3.0)
  door_y: [door_y0, door_y1]
  wall_x: [room, 2 * room]
  first_slot: randint(0, 3 * rooms - 1)
  shift: randint(1, rooms - 1)
scenario:
  workspace: {x_m: [0.0, rooms * room], y_m: [0.0, room]}
  timeout_s: 300
  d_min_m: 0.5
  horizon_s: 1.5
  zones:
    count: rooms - 1
    each:
      center: ['wall_x[i]', 'door_y[i]']
      length_m: 0.8
      width_m: door
      approach_m: 1.0
  obstacles:
    count: 2 * (rooms - 1)
    let:
      w: i // 2
      below: i % 2 == 0
      bottom: 0.0 if below else door_y[w] + door / 2
      top: door_y[w] - door / 2 if below else room
    each:
      center: ['wall_x[w]', (bottom + top) / 2]
      length_m: wall
      width_m: top - bottom
robots:
  count: randint(3, min(6, 3 * rooms))
  let:
    start_slot: (first_slot + i) % (3 * rooms)
    a: start_slot // 3
    b: (a + shift) % rooms
    slot_y: 0.8 + 1.2 * (start_slot % 3)
    s: 1 if b > a else -1
    lo: min(a, b)
    a_x: a * room + (room / 2 if 0 < a < rooms - 1 else (1.4 if a == 0 else room - 1.4))
    b_x: b * room + (room / 2 if 0 < b < rooms - 1 else (1.4 if b == 0 else room - 1.4))
    start: ['a_x + uniform(-0.15, 0.15)', 'slot_y + uniform(-0.15, 0.15)']
    goal: ['b_x + uniform(-0.15, 0.15)', 'slot_y + uniform(-0.15, 0.15)']
    near: "[[wall_x[lo] - s, door_y[lo]], [wall_x[lo] + s, door_y[lo]]]"
    two: "[[wall_x[0] - s, door_y[0]], [wall_x[0] + s, door_y[0]], [wall_x[1] - s, door_y[1]], [wall_x[1] + s, door_y[1]]] if s == 1 else [[wall_x[1] - s, door_y[1]], [wall_x[1] + s, door_y[1]], [wall_x[0] - s, door_y[0]], [wall_x[0] + s, door_y[0]]]"
    load: choice([0, 0, 1])
  each:
    start: {x_m: 'start[0]', y_m: 'start[1]', heading_deg: 'heading(start, near[0])'}
    goal: goal
    waypoints: "[near[0], near[1], goal] if abs(b - a) == 1 else [two[0], two[1], two[2], two[3], goal]"
    load: load
    arm: "'loaded_transport' if load == 1 else 'safe_locomotion'"
    urgency: uniform(0, 1)
