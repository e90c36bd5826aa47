# The default scenario (3-lane highway in mixed traffic), the game planner, seed 1.
description: "highway3 in traffic, game planner"
scenario: ../../configs/sumo/highway.yaml
seed: 1
variant: game
duration_s: 20
checkpoints_s: [5, 10, 15, 20]
