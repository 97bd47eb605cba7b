# yaml-language-server: $schema=../docs/scenario.schema.json
description: >-
  A 10 m × 6 m room (ROS map_server map, 0.05 m cells, maps/dead_end) with a dead-end
  alcove, open toward the robot, across the straight line to the goal behind it: the
  U-shaped local minimum as a map. The paper's field pulls the robot to the alcove's back
  wall and stops it there; an escape strategy has to lead it out and around.
units: {meters_per_unit: 0.1}
sim: {dt: 1.0, max_steps: 1500}
robot: {start: [15, 30], velocity: [0.5, 0.0], radius: 1.5}
goal: {position: [85, 30], tolerance: 1.0}
map: {yaml: maps/dead_end/map.yaml, influence: 4.0}
planner: {kind: fuzzy}
expect: {traditional: stuck, improved: stuck, fuzzy: stuck, fuzzy+wall_follow: reached,
         fuzzy+virtual_goal: stuck, fuzzy+random_walk: stuck, orca: stuck, dwa: stuck}
