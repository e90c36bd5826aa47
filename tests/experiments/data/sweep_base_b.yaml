# A second base scenario of the sweep tests (a sweep with `scenarios:`); the grid keys exist here
# too, with other values than in sweep_base.yaml.
name: sweep-test-base-b
hypotheses:
  lane_change_prior: 0.1
  speed_prior: 0.5
planner:
  variant: game
  politeness: 2.0
sim:
  duration_s: 40
