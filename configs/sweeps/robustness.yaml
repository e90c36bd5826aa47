# The robustness study of issue #35 (a usable plan at every replan): the game planner on four
# networks (the highway, the on-ramp merge, the lane drop and the curved road) at lane-change
# priors 0.01, 0.5 and 0.99 over 40 traffic seeds. 4 x 3 x 40 = 480 runs of `mhgame run`.
# The report groups them per network x prior: replans without a solver plan (previous + brake),
# the longest run of them, collisions by class, replan latency, jerk and time loss
# (docs/reports/robustness/README.md).
#   mhgame sweep configs/sweeps/robustness.yaml --jobs 2 --out results/robustness
#   mhgame report results/robustness/results.sqlite --by scenario,hypotheses.lane_change_prior \
#     --out docs/reports/robustness
name: robustness
scenarios:
  highway: ../sumo/highway.yaml
  onramp: ../sumo/onramp.yaml
  lanedrop: ../sumo/lanedrop.yaml
  curved: ../sumo/curved.yaml
grid:
  hypotheses.lane_change_prior: [0.01, 0.5, 0.99]
seeds: {first: 1, count: 40}
variants: [game]
timeout_s: 1800
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 48          # 10 runs per array task
  time: "02:00:00"
  cpus_per_task: 1
