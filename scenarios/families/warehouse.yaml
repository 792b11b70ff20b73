# yaml-language-server: $schema=../../schemas/family.schema.json
family: warehouse
title: A warehouse grid of aisles and cross-aisles, each crossing a shared zone
description: >
  Two to four north-south aisles cross two to four east-west cross-aisles on a 2.6 m pitch;
  every crossing is a shared zone (1.4 m square, one robot at a time) and the blocks between
  them are shelves. Around the grid runs an open perimeter road. Three to six robots (at most
  two per cross-aisle and per aisle) enter at the west or east end of a cross-aisle, each at its
  own, drive along it to an aisle, turn and leave the grid at that aisle's north or south end,
  each at its own. Traffic keeps right: each direction has its own
  lane, 0.3 m off the centre line, so robots meeting in an aisle pass each other. Random
  loads and urgencies; each robot waits for a crossing on its route before it.
let:
  cols: randint(2, 4)
  rows: randint(2, 4)
  pitch: 2.6
  aisle: 1.4
  lane: 0.3
  margin: 1.6
  width: 2 * margin + (cols - 1) * pitch
  height: 2 * margin + (rows - 1) * pitch
  first_start: randint(0, 2 * rows - 1)
  first_goal: randint(0, 2 * cols - 1)
scenario:
  workspace: {x_m: [0.0, width], y_m: [0.0, height]}
  timeout_s: 400
  d_min_m: 0.5
  horizon_s: 1.5
  zones:
    count: cols * rows
    let:
      c: i % cols
      r: i // cols
    each:
      center: [margin + c * pitch, margin + r * pitch]
      length_m: aisle
      width_m: aisle
      approach_m: 1.0
  obstacles:
    count: (cols - 1) * (rows - 1)
    let:
      c: i % (cols - 1)
      r: i // (cols - 1)
    each:
      center: [margin + (c + 0.5) * pitch, margin + (r + 0.5) * pitch]
      length_m: pitch - aisle
      width_m: pitch - aisle
robots:
  count: randint(3, min(6, 2 * rows, 2 * cols))
  let:
    entry: (first_start + i) % (2 * rows)
    exit: (first_goal + i) % (2 * cols)
    east: 1 if entry % 2 == 0 else -1
    row: entry // 2
    col: exit // 2
    north: 1 if exit % 2 == 0 else -1
    y_lane: margin + row * pitch - lane * east
    x_lane: margin + col * pitch + lane * north
    start: [0.4 if east == 1 else width - 0.4, y_lane]
    goal: [x_lane, height - 0.4 if north == 1 else 0.4]
    load: choice([0, 0, 1])
  each:
    start: {x_m: 'start[0]', y_m: 'start[1]', heading_deg: '0 if east == 1 else 180'}
    goal: goal
    waypoints: [[x_lane, y_lane], goal]
    load: load
    arm: "'loaded_transport' if load == 1 else 'safe_locomotion'"
    urgency: uniform(0, 1)
