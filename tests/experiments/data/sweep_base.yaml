# Base scenario of the sweep tests (read by the fake worker only; the grid keys exist here).
name: sweep-test-base
hypotheses:
  lane_change_prior: 0.5
  speed_prior: 0.5
planner:
  variant: game
  politeness: 1.0
sim:
  duration_s: 60
