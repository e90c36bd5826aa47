# Lane drop in traffic: the ego starts in the ending lane 700 m before the drop (x = 1496) and
# must merge left (at about 18 to 25 s after its insertion).
description: "lanedrop 3 -> 2, merge out of the ending lane in traffic, game planner"
scenario: ../../configs/sumo/lanedrop.yaml
seed: 2
variant: game
duration_s: 25
checkpoints_s: [5, 12, 18, 25]
