# A small version of robustness.yaml to check the pipeline end to end: the four networks at
# prior 0.5 over 2 seeds (8 runs).
#   mhgame sweep configs/sweeps/robustness-smoke.yaml --jobs 2 --out results/robustness-smoke
#   mhgame report results/robustness-smoke/results.sqlite \
#     --by scenario,hypotheses.lane_change_prior
name: robustness-smoke
scenarios:
  highway: ../sumo/highway.yaml
  onramp: ../sumo/onramp.yaml
  lanedrop: ../sumo/lanedrop.yaml
  curved: ../sumo/curved.yaml
grid:
  hypotheses.lane_change_prior: [0.5]
seeds: {first: 1, count: 2}
variants: [game]
timeout_s: 1800
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 4
  time: "00:30:00"
