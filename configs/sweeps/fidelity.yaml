# The fidelity study of issue #37: SUMO's sublane model on (sumo.lateral_resolution 0.8, the
# default) and off (0: one lane per car, lane changes in one step), on the highway, the on-ramp
# merge and the lane drop, for the game planner and for SUMO driving the ego (variant sumo),
# 40 traffic seeds each. 3 x 2 x 2 x 40 = 480 runs of `mhgame run`.
# The report groups them per network x model, and variant: collisions by class, comfort, time loss
# and wall time (docs/reports/fidelity/README.md).
#   mhgame sweep configs/sweeps/fidelity.yaml --jobs 2 --out results/fidelity
#   mhgame report results/fidelity/results.sqlite \
#     --by scenario,sumo.lateral_resolution --out docs/reports/fidelity
name: fidelity
scenarios:
  highway: ../sumo/highway.yaml
  onramp: ../sumo/onramp.yaml
  lanedrop: ../sumo/lanedrop.yaml
grid:
  sumo.lateral_resolution: [0, 0.8]
seeds: {first: 1, count: 40}
variants: [game, sumo]
timeout_s: 1800
jobs: 2
run_args: [--no-plot]   # mhgame run: skip the per-run plot
slurm:
  shards: 48          # 10 runs per array task
  time: "02:00:00"
  cpus_per_task: 1
