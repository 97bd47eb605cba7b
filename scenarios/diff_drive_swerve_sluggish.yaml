# yaml-language-server: $schema=../docs/scenario.schema.json
description: >-
  A differential-drive robot (max_accel 0.25 units/s², max_omega 0.05 rad/s) runs at 1 unit/s toward an
  obstacle 3.5 units ahead, slightly off its line; the point robot swerves at once. The
  same world in diff_drive_swerve_agile / _limited / _sluggish differs only in max_omega:
  at 0.05 rad/s no planner can turn before contact; DWA, searching (v, ω), brakes and
  stops short of it (stuck, not hit).
units: {meters_per_unit: 0.1}
sim: {dt: 0.5, max_steps: 400}
robot:
  start: [0, 0]
  velocity: [1.0, 0]
  radius: 0.5
  kinematics: {model: diff_drive, max_omega: 0.05, max_accel: 0.25}
goal: {position: [20, 0], tolerance: 0.5}
obstacles:
  - {name: ahead, position: [5, 0.4], radius: 1.0, influence: 2.0}
planner: {kind: fuzzy}
expect: {traditional: collision, improved: collision, fuzzy: collision, orca: collision, dwa: stuck}
