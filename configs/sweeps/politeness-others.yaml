# Politeness that acts on others (issue #38): the politeness setting (hypotheses.politeness,
# which scales every replica's weight p/(1-p) in the ego's cost and the headway the lane choice
# leaves a new follower, hypotheses.politeness_lane_choice) at 0, 0.25, 0.5, 1 and 2, with
# yield hypotheses for the car the ego moves in front of, on the on-ramp merge, the lane drop
# and the forced cut-in of ramp traffic into the ego's lane; fixed beliefs (the default
# priors), 40 traffic seeds paired across the settings, one solver thread per run.
# 3 x 5 x 40 = 600 runs of `mhgame run` (about 30 min with 2 jobs on 2 cores). The report
# groups them per scenario x politeness: the braking the ego's lane changes impose on their
# followers (imposed_*), the follower's braking, time loss, collisions and no-plan share
# (docs/reports/politeness-others/README.md).
#   mhgame sweep configs/sweeps/politeness-others.yaml --jobs 2 --out results/politeness-others
#   mhgame report results/politeness-others/results.sqlite \
#     --by scenario,hypotheses.politeness --out docs/reports/politeness-others
name: politeness-others
scenarios:
  onramp: ../sumo/onramp.yaml
  lanedrop: ../sumo/lanedrop.yaml
  cutin: ../sumo/cutin.yaml
grid:
  hypotheses.politeness: [0, 0.25, 0.5, 1, 2]
  hypotheses.yield_hypotheses: [true]
seeds: {first: 1, count: 40}
set: [planner.solver_threads=1]  # two runs at a time on two cores
variants: [game]
timeout_s: 1800
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 60          # 10 runs per array task
  time: "02:00:00"
  cpus_per_task: 1
