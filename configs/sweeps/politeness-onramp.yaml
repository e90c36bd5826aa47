# The politeness prior where the ego must merge: the on-ramp, the lane-change prior
# (hypotheses.lane_change_prior) at 0.01, 0.5 and 0.99 over 20 traffic seeds, the game planner
# beside SUMO driving the ego (variant sumo: the prior does not act on it, so its three rows
# are one baseline three times). 3 x 20 x 2 = 120 runs of `mhgame run`; pairs on seeds.
#   mhgame sweep configs/sweeps/politeness-onramp.yaml --jobs 2 --out results/politeness-onramp
#   mhgame report results/politeness-onramp/results.sqlite --out docs/reports/politeness-onramp
name: politeness-onramp
base: ../sumo/onramp.yaml
grid:
  hypotheses.lane_change_prior: [0.01, 0.5, 0.99]
seeds: {first: 1, count: 20}
variants: [game, sumo]
timeout_s: 1800
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 12          # 10 runs per array task
  time: "02:00:00"
  cpus_per_task: 1
