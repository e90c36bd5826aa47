# The politeness study: the prior probability that the neighbour yields to a lane change
# (hypotheses.lane_change_prior) from 0.01 to 0.99, 20 traffic seeds, the five planner variants
# on the default highway. 7 x 20 x 5 = 700 runs of `mhgame run`; the same seed gives every
# variant the same background traffic, so variants are compared pairwise on seeds.
#   mhgame sweep configs/sweeps/politeness.yaml --jobs 2 --out results/politeness
#   mhgame report results/politeness/results.sqlite
name: politeness
base: ../sumo/highway.yaml
grid:
  hypotheses.lane_change_prior: [0.01, 0.1, 0.3, 0.5, 0.7, 0.9, 0.99]
seeds: {first: 1, count: 20}
variants: [game, ignore, cautious, predict_then_plan, sumo]
timeout_s: 1800
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 35          # 20 runs per array task
  time: "04:00:00"
  cpus_per_task: 1
