# The default scenario with another seed and the predict-then-plan baseline.
description: "highway3 in traffic, predict-then-plan baseline, seed 7"
scenario: ../../configs/sumo/highway.yaml
seed: 7
variant: predict_then_plan
duration_s: 20
checkpoints_s: [5, 10, 15, 20]
