# The default closed-loop scenario: the ego drives 60 s on a straight 3-lane highway (3 km) with
# about 50 background cars (mixed types, 20 to 33 m/s), replanning the multi-hypothesis game at
# 5 Hz over a 6 s horizon. Relative paths start at this file's folder.
name: highway
description: "3-lane highway, 60 s, lane-change and keep-lane hypotheses for the 3 nearest cars"
sumo:
  network: ../../networks/highway3/highway3.net.xml
  routes: [../../networks/highway3/highway3.rou.xml]
  step_length: 0.1
  seed: 1
  # SUMO's sublane model: background cars see an ego that straddles two lanes and change
  # lanes over seconds (SL2015, 1 m/s lateral). 0: one lane per car, lane changes in one step.
  lateral_resolution: 0.8
  # Background drivers: standard (the route file's types), cooperative, uncooperative, varied
  # (lane-change eagerness and followers drawn per car, docs/closed-loop.md "Traffic").
  traffic_mix: standard
ego:
  route: [hw]
  depart_lane: "1"
  depart_pos: 150
  depart_time: 40          # let the background traffic fill the road first
  depart_speed: 25
  desired_speed: 30
episode:
  duration_s: 60
  stop_on_collision: true
planner:
  variant: game
  horizon_s: 6
  knot_dt: 0.2
  replan_period_s: 0.2
  max_outer_iterations: 20
  max_lq_solves: 50
  # A solve that has not converged after 50 LQ solves is solved again under the other stage
  # concept (here constraint_preserving, the authors') with at most 150 more: on highway
  # seeds 1-20 a third of the fallbacks of one nash solve capped at 400, at twice its speed
  # (docs/benchmarks.md, closed-loop bench). none: no second solve.
  retry_stage_equilibrium: other
  retry_max_lq_solves: 150
  # Both concepts solve every replan, in two threads: the replan takes the converged result
  # with fewer LQ solves (nash on a tie), so a nash solve that will not converge no longer
  # delays the retry. Replan p95 53 -> 20 ms, 7 players 51 -> 12 ms on highway seeds 1-20
  # (docs/benchmarks.md, closed-loop bench). The results do not depend on the threads: with
  # solver_threads 1 the two solve one after the other (for sweeps with a run per core).
  retry_choice: fewest_lq_solves
  solver_threads: 2
scene:
  range_ahead_m: 100
  range_behind_m: 50
  max_cars: 3
hypotheses:
  lane_change_prior: 0.1
  # Politeness apart from beliefs: a replica's cost enters the ego's with weight
  # politeness x p/(1-p) (1: the paper's odds; docs/closed-loop.md "Politeness").
  politeness: 1
  # Yield hypotheses for the car the ego moves in front of (a replica that keeps a headway
  # behind the ego, and one the ego keeps clear of).
  yield_hypotheses: false
  # fixed: the priors at every replan; bayes: each car's beliefs updated from its motion.
  belief: fixed
