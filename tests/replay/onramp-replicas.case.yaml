# On-ramp merge with another seed and replica-owned collision constraints (as in the paper).
description: "onramp, merge in traffic, responsibility replicas, seed 5"
scenario: ../../configs/sumo/onramp.yaml
seed: 5
variant: game
duration_s: 25
set:
  - planner.responsibility=replicas
checkpoints_s: [8, 16, 20, 25]
