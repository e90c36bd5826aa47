# SUMO drives the ego (no planner): pins the co-simulation and the background traffic alone.
description: "highway3 in traffic, ego driven by SUMO, seed 11"
scenario: ../../configs/sumo/highway.yaml
seed: 11
variant: sumo
duration_s: 20
checkpoints_s: [5, 10, 15, 20]
