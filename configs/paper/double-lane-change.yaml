# Example C of the paper (Fig. 3): double lane change with two independent hypotheses.
# Three lanes (centres -6, -2, +2). The ego moves from the left lane into the middle lane in front
# of a red car of uncertain speed (p.red_fast) while a green car in the right lane may also move
# into the middle lane (p.green_lane_change; its stay-in-lane hypothesis is not modelled).
# Numbers from the authors' scripts (docs/paper.md), except: the authors ran
# T = 100, dt = 0.25 and gave the slow red replica weight 0; the paper says 50 knots and
# p/(1-p), which we follow (set hypotheses[0].politeness to 0 for the authors' weight).
name: double-lane-change
description: "Example C: double lane change (p.red_fast, p.green_lane_change)"
p:
  red_fast: 0.99
  green_lane_change: 0.99
horizon: {knots: 50, dt: 0.5}
integrator: zero_order_hold
collision_distance: 3.354102
lanes: {centers: [-6, -2, 2], width: 4}
solver:
  stage_equilibrium: nash
ego:
  state: [-6, 0, 0, 1]
  control_weights: [100, 0.1]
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
    state: [2, 10, 0, 1]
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
