# A small version of politeness.yaml for tests and a quick look: 2 priors x 2 seeds x 2 variants
# (8 runs) on the default highway.
#   mhgame sweep configs/sweeps/politeness-smoke.yaml --jobs 2 --out results/politeness-smoke
name: politeness-smoke
base: ../sumo/highway.yaml
grid:
  hypotheses.lane_change_prior: [0.1, 0.9]
seeds: {first: 1, count: 2}
variants: [game, ignore]
timeout_s: 600
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 4
  time: "00:30:00"
