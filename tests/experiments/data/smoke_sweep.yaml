# The smoke sweep of the orchestration tests: 2 values x 2 seeds x 2 variants, fake worker.
name: smoke
base: sweep_base.yaml
grid:
  hypotheses.lane_change_prior: [0.1, 0.9]
seeds: {first: 1, count: 2}
variants: [game, ignore]
timeout_s: 30
jobs: 2
command: [../fake_worker.sh]
