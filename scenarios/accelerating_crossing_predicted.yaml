# yaml-language-server: $schema=../docs/scenario.schema.json
description: >-
  An obstacle starts at rest 20 units beside the robot's path and accelerates across it at
  0.4 units/s², reaching the path (at 8 units/s) just as the robot arrives. The improved
  planner has a strong fixed velocity gain (k_v_rep 400). prediction_horizon 6 s: the velocity terms see v + 6·a, the improved planner repels earlier and passes (min clearance 0.33), then makes no progress toward the goal for 60 s: the velocity term of the ever faster receding obstacle (eq 10, outer branch, paper reading) pushes it back; the traditional planner has no velocity term, and the fuzzy planner's bounded K'_v does not change its outcome.
units: {meters_per_unit: 0.1}
sim: {dt: 1.0, max_steps: 300}
robot: {start: [0, 0], velocity: [0.5, 0], radius: 0.5}
goal: {position: [30, 0], tolerance: 0.5}
obstacles:
  - {name: crossing, position: [6, -20], acceleration: [0, 0.4], radius: 1.0, influence: 3.0}
planner: {kind: improved, k_v_rep: 400, prediction_horizon: 6}
expect: {traditional: collision, improved: stuck, fuzzy: collision, orca: reached, dwa: reached}
