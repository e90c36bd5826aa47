# Lane drop with another seed and the cautious baseline.
description: "lanedrop 3 -> 2, merge out of the ending lane in traffic, cautious baseline, seed 3"
scenario: ../../configs/sumo/lanedrop.yaml
seed: 3
variant: cautious
duration_s: 25
checkpoints_s: [5, 12, 18, 25]
