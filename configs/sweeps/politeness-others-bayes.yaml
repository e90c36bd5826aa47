# The bayes arm of politeness-others.yaml (issue #38): the ends of its politeness scale (0 and
# 2) with online beliefs (hypotheses.belief: bayes) instead of the fixed priors, the same three
# scenarios and 40 seeds, paired on the seeds with that sweep: 240 runs.
#   mhgame sweep configs/sweeps/politeness-others-bayes.yaml --jobs 2 \
#     --out results/politeness-others-bayes
#   mhgame report results/politeness-others-bayes/results.sqlite \
#     --by scenario,hypotheses.politeness --out docs/reports/politeness-others/bayes
name: politeness-others-bayes
scenarios:
  onramp: ../sumo/onramp.yaml
  lanedrop: ../sumo/lanedrop.yaml
  cutin: ../sumo/cutin.yaml
grid:
  hypotheses.politeness: [0, 2]
  hypotheses.yield_hypotheses: [true]
  hypotheses.belief: [bayes]
seeds: {first: 1, count: 40}
set: [planner.solver_threads=1]  # two runs at a time on two cores
variants: [game]
timeout_s: 1800
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 24          # 10 runs per array task
  time: "02:00:00"
  cpus_per_task: 1
