# A variant of Example C (configs/paper/double-lane-change.yaml) in which the paper's words hold:
# with both probabilities high, (p.red_fast, p.green_lane_change) = (0.99, 0.99), the ego's speed
# is a compromise between its speeds when it owns only the red car's avoidance (0.99, 0.01) and
# only the green car's (0.01, 0.99), and the green car's collision constraint is active.
# Found by scripts/paper-c-search (docs/paper.md, "Example C"): with the authors' numbers
# the green car's constraint is never active. Changed from them, and only these: the authors'
# stage concept (constraint_preserving), the green car starts at p_long 4 instead of 10 (closer
# ahead of the ego), and the ego's longitudinal acceleration weight is 10 instead of 0.1 (with
# 0.1 the converged compromises of the search reverse the ego at up to -10 in one knot). This is
# one of 4 of the 120 searched settings; its neighbours do not all show it.
name: double-lane-change-compromise
description: "Example C, a variant that shows the compromise (constraint_preserving; green starts at 4, ego long. weight 10)"
p:
  red_fast: 0.99
  green_lane_change: 0.99
horizon: {knots: 50, dt: 0.5}
integrator: zero_order_hold
collision_distance: 3.354102
lanes: {centers: [-6, -2, 2], width: 4}
solver:
  stage_equilibrium: constraint_preserving
ego:
  state: [-6, 0, 0, 1]
  control_weights: [100, 10]  # authors: [100, 0.1]
  speed: {target: 1, weight: 10}
  lane: {center: -2, weight: 100, from_stage: 20}
  terminal_lateral: -2
cars:
  - name: red
    state: [-2, -10, 0, 1]
    control_weights: [100, 0.1]
    speed: {target: 1, weight: 10}
    lane: {center: -2, weight: 100, from_stage: 0}
    terminal_lateral: -2
  - name: green
    state: [2, 4, 0, 1]  # authors: [2, 10, 0, 1]
    control_weights: [100, 0.1]
    speed: {target: 1, weight: 10}
    lane: {center: -2, weight: 100, from_stage: 20}
    terminal_lateral: -2
hypotheses:
  - car: red
    name: slow
    p: 1-red_fast
  - car: red
    name: fast
    p: red_fast
    state: [-2, -10, 0, 3]
    speed: {target: 3, weight: 10}
  - car: green
    name: lane_change
    agent: green
    p: green_lane_change
