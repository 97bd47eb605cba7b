# yaml-language-server: $schema=../docs/scenario.schema.json
description: >-
  The TurtleBot3 world (ROS map_server map, 0.05 m cells, maps/turtlebot3_world) with two
  people walking through it. The robot (0.1 m radius) crosses the arena between the pillars
  from the lower left to the upper right while one walker crosses its way and one walks
  toward it.
units: {meters_per_unit: 0.1}
sim: {dt: 0.5, max_steps: 1200}
robot: {start: [-18, -6], velocity: [0.5, 0.0], radius: 1.0}
goal: {position: [18, 8], tolerance: 0.5}
map: {yaml: maps/turtlebot3_world/map.yaml, influence: 3.0}
obstacles:
  - {name: crossing walker, position: [2, -14], velocity: [0.0, 0.4], radius: 1.5, influence: 3.0}
  - {name: oncoming walker, position: [16, 6], velocity: [-0.35, -0.1], radius: 1.5, influence: 3.0}
planner: {kind: fuzzy}
expect: {traditional: reached, improved: reached, fuzzy: reached, orca: reached, dwa: reached}
