# A scripted cut-in on highway3: a slower car is forced into the ego's lane at t = 4 s.
description: "highway3, scripted cut-in at t = 4 s, game planner"
scenario: scenarios/cut-in.yaml
seed: 1
variant: game
duration_s: 14
checkpoints_s: [3, 6, 9, 14]
