# The fidelity study's second part (issue #37): the game planner against background drivers of
# different kinds (sumo.traffic_mix standard, uncooperative, varied) at lane-change priors that
# fit them or do not (0.01: "nobody changes lanes", wrong against eager lane changers; 0.5),
# on the highway and the lane drop, sublane model on, 10 traffic seeds.
# 2 x 3 x 2 x 10 = 120 runs of `mhgame run`; hypothesis accuracy (hyp_*) is the point.
#   mhgame sweep configs/sweeps/fidelity-mixes.yaml --jobs 2 --out results/fidelity-mixes
#   mhgame report results/fidelity-mixes/results.sqlite \
#     --by scenario,sumo.traffic_mix,hypotheses.lane_change_prior --out docs/reports/fidelity/mixes
name: fidelity-mixes
scenarios:
  highway: ../sumo/highway.yaml
  lanedrop: ../sumo/lanedrop.yaml
grid:
  sumo.traffic_mix: [standard, uncooperative, varied]
  hypotheses.lane_change_prior: [0.01, 0.5]
seeds: {first: 1, count: 10}
variants: [game]
timeout_s: 1800
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 12          # 10 runs per array task
  time: "02:00:00"
  cpus_per_task: 1
