# yaml-language-server: $schema=../docs/scenario.schema.json
description: >-
  Failure case of the traditional method: a corridor of obstacles slightly wider than the
  robot; repulsion from both walls makes the traditional planner swing from side to side.
units: {meters_per_unit: 0.1}
sim: {dt: 1.0, max_steps: 1000}
robot: {start: [0, 0], velocity: [0.5, 0.0], radius: 0.5}
goal: {position: [30, 1], tolerance: 0.5}
obstacles:
  - {position: [10, 1.8], radius: 0.5, influence: 5.0}
  - {position: [12, 1.8], radius: 0.5, influence: 5.0}
  - {position: [14, 1.8], radius: 0.5, influence: 5.0}
  - {position: [16, 1.8], radius: 0.5, influence: 5.0}
  - {position: [10, -1.8], radius: 0.5, influence: 5.0}
  - {position: [12, -1.8], radius: 0.5, influence: 5.0}
  - {position: [14, -1.8], radius: 0.5, influence: 5.0}
  - {position: [16, -1.8], radius: 0.5, influence: 5.0}
planner: {kind: fuzzy}
expect: {traditional: stuck, improved: stuck, fuzzy: reached}
