# Example A of the paper (Fig. 1): passing slow-moving traffic.
# The red car ahead in the right lane may change into the ego's (left) lane; p.lane_change is the
# probability of that hypothesis, the stay-in-lane replica has 1 - p. Numbers from the authors'
# scripts (docs/paper.md). Units are the paper's (speeds of 1 to 3 per s).
name: passing
description: "Example A: the ego passes a red car that may cut in (p = lane-change probability)"
p:
  lane_change: 0.5
horizon: {knots: 50, dt: 0.5}
integrator: explicit_euler
collision_distance: 3.354102   # 2 * sqrt(1.5^2 + 0.75^2): one circle per car
lanes: {centers: [-2, 2], width: 4}
solver:
  stage_equilibrium: nash
ego:
  state: [-2, -15, 0, 2.05]
  guess_state: [-2, -15, 0, 1]       # the authors' symmetry-breaking initial guess
  control_weights: [100, 100]
  speed: {target: 2.05, weight: 1}
  terminal_lateral: -2
cars:
  - name: red
    state: [2, 0, 0, 1]
    control_weights: [1, 10]
    speed: {target: 1, weight: 1}
  - name: green
    state: [2, 13, 0, 1]
    control_weights: [1, 1]
    speed: {target: 1, weight: 1}
    terminal_lateral: 2
    avoids_ego: true
    politeness: 0                    # a car the ego is certain about: no politeness term
hypotheses:
  - car: red
    name: stay
    p: 1-lane_change
    terminal_lateral: 2
    avoids_ego: false                # it never meets the ego; it keeps clear of green instead
    avoid: [green]
  - car: red
    name: lane_change
    p: lane_change
    terminal_lateral: -2
    guess_state: [2, 0, -0.1, 2]
    bounds:
      - {component: p_lat, min: -2.1}  # must not pass the left lane centre by more than 0.1
