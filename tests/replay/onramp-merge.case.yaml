# On-ramp merge in traffic: the ego enters from the ramp behind a car and merges into a gap
# between highway cars before the acceleration lane ends (about 20 s after its insertion).
description: "onramp, merge from the acceleration lane into a gap in traffic, game planner"
scenario: ../../configs/sumo/onramp.yaml
seed: 6
variant: game
duration_s: 25
checkpoints_s: [8, 16, 20, 25]
