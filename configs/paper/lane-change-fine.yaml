# Example B at T = 100, dt = 0.25 (same 25 s horizon). Example B of the paper (Fig. 2): the ego changes into the left lane in front of a red car whose
# speed is uncertain; p.fast is the probability that red is the fast one (desired speed 3, not 2).
# Numbers from the authors' scripts (docs/paper.md).
name: lane-change-fine
description: "Example B: lane change in front of a car of uncertain speed (p = P(red is fast))"
p:
  fast: 0.66
horizon: {knots: 100, dt: 0.25}
integrator: explicit_euler
collision_distance: 3.354102
lanes: {centers: [-2, 2], width: 4}
solver:
  stage_equilibrium: constraint_preserving   # the authors' concept, behind their numbers
ego:
  state: [2, 0, 0, 1]
  guess_state: [2, 0, -0.1, 1]
  control_weights: [0.1, 0.1]
  speed: {target: 1, weight: 100}
  lane: {center: -2, weight: 100, from_stage: 40}   # the same time (10 s) as stage 20 at dt 0.5
  terminal_lateral: -2
cars:
  - name: red
    state: [-2, -10, 0, 2]
    control_weights: [0.1, 0.1]
    speed: {target: 2, weight: 100}
    lane: {center: -2, weight: 100, from_stage: 0}
    terminal_lateral: -2
  - name: green
    state: [2, -5, 0, 1]
    control_weights: [0.1, 0.1]
    speed: {target: 1, weight: 100}
    terminal_lateral: 2
    politeness: 0
hypotheses:
  - car: red
    name: slow
    p: 1-fast
    guess_state: [-2, -10, 0, 0]     # the authors start the replicas' guess at rest
  - car: red
    name: fast
    p: fast
    state: [-2, -10, 0, 3]
    speed: {target: 3, weight: 100}
    guess_state: [-2, -10, 0, 0]
