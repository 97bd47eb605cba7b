# yaml-language-server: $schema=../docs/sweep.schema.json
# The bigger measurement behind docs/model.md "Escapes": 1,000 random-walls worlds
# (fuzzapf_cli/randomized.py: random_walls), the fuzzy planner with and without each
# local-minimum escape strategy, paired on the same worlds (about 4 minutes on one core).
name: random_walls_escapes_1000
description: 1,000 worlds of 3-6 random walls across the way; fuzzy with and without each escape strategy
episodes: 1000
seed: 2
planners: [fuzzy, fuzzy+wall_follow, fuzzy+virtual_goal, fuzzy+random_walk]
kinds: [random_walls]
