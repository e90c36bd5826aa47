# Curves: the ego drives the repository's curved 3-lane road (networks/curved: 200 m straight, a
# left and a right quarter circle of radius 250 m, 200 m straight; 1185 m, 27.78 m/s) in
# background traffic like highway3's (about 1900 veh/h, a prefill, the same mix:
# networks/curved/curved-traffic.rou.xml). The ego starts 20 m into the road after 40 s of
# warm-up and drives 40 s, not 60: at the speed limit it covers at most 1111 m in 40 s and ends
# before the last 30 m of the route (where an episode stops with route_end); 60 s would need
# 1670 m. It is on the curves from about 7 s to 35 s. Relative paths start at this file's folder.
name: curved
description: "curved 3-lane road (left and right arcs, R = 250 m) in traffic, 40 s"
sumo:
  network: ../../networks/curved/curved.net.xml
  routes: [../../networks/curved/curved-traffic.rou.xml]
  step_length: 0.1
  seed: 1
  # SUMO's sublane model: background cars see an ego that straddles two lanes and change
  # lanes over seconds (SL2015, 1 m/s lateral). 0: one lane per car, lane changes in one step.
  lateral_resolution: 0.8
  # Background drivers: standard (the route file's types), cooperative, uncooperative, varied
  # (lane-change eagerness and followers drawn per car, docs/closed-loop.md "Traffic").
  traffic_mix: standard
ego:
  route: [approach, arc_left, arc_right, exit]
  depart_lane: "1"
  depart_pos: 20
  depart_time: 40          # let the background traffic fill the road first
  depart_speed: 25
  desired_speed: 30
episode:
  duration_s: 40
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
