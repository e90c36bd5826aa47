# Lane drop: 3 lanes (edge ld3, 1.5 km) narrow to 2 (ld2); the rightmost lane ends at x = 1496.
# The ego starts in the rightmost lane 700 m before the drop, in background traffic of about
# 1800 veh/h, and must merge left into the continuing lanes. Relative paths start at this file's
# folder.
name: lanedrop
description: "lane drop 3 -> 2: the ego starts in the ending lane and merges left, 40 s"
sumo:
  network: ../../networks/lanedrop/lanedrop.net.xml
  routes: [../../networks/lanedrop/lanedrop.rou.xml]
  step_length: 0.1
  seed: 2
  # SUMO's sublane model: background cars see an ego that straddles two lanes and change
  # lanes over seconds (SL2015, 1 m/s lateral). 0: one lane per car, lane changes in one step.
  lateral_resolution: 0.8
  # Background drivers: standard (the route file's types), cooperative, uncooperative, varied
  # (lane-change eagerness and followers drawn per car, docs/closed-loop.md "Traffic").
  traffic_mix: standard
ego:
  route: [ld3, ld2]
  depart_lane: "0"
  depart_pos: 800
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
