# Online beliefs against fixed priors (issue #38): hypotheses.belief fixed and bayes on the
# highway and the forced cut-in, with the route files' drivers (standard) and with drivers that
# change lanes far more than the prior says (uncooperative, sumo.traffic_mix), 15 traffic seeds
# paired across the settings. 2 x 2 x 2 x 15 = 120 runs of `mhgame run`. The report compares the
# lane-change hypotheses' calibration (Brier score, log-likelihood, reliability) and the no-plan
# share (docs/reports/beliefs/README.md).
#   mhgame sweep configs/sweeps/beliefs.yaml --jobs 2 --out results/beliefs
#   mhgame report results/beliefs/results.sqlite \
#     --by scenario,sumo.traffic_mix,hypotheses.belief --out docs/reports/beliefs
name: beliefs
scenarios:
  highway: ../sumo/highway.yaml
  cutin: ../sumo/cutin.yaml
grid:
  sumo.traffic_mix: [standard, uncooperative]
  hypotheses.belief: [fixed, bayes]
seeds: {first: 1, count: 15}
variants: [game]
timeout_s: 1800
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 12          # 10 runs per array task
  time: "01:00:00"
  cpus_per_task: 1
