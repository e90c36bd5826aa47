# Dense on-ramp merge: as onramp.yaml, with about 2900 veh/h on the highway (onramp: 1800) and
# 360 veh/h from the ramp, so that the ego merges in front of a follower in most episodes.
# On-ramp merge: the ego enters from the 1-lane ramp onto a 2-lane highway; it must merge from
# the acceleration lane (edge merge, lane 0, ends at x = 1096) into the highway's lanes before it
# ends, then drive on along hw_down. Background traffic on the highway and the ramp. Relative
# paths start at this file's folder.
name: onramp-dense
description: "on-ramp merge onto a 2-lane highway in dense traffic, 40 s"
sumo:
  network: ../../networks/onramp/onramp.net.xml
  routes: [../../networks/onramp/onramp-dense.rou.xml]
  step_length: 0.1
  seed: 3
  # SUMO's sublane model: background cars see an ego that straddles two lanes and change
  # lanes over seconds (SL2015, 1 m/s lateral). 0: one lane per car, lane changes in one step.
  lateral_resolution: 0.8
  # Background drivers: standard (the route file's types), cooperative, uncooperative, varied
  # (lane-change eagerness and followers drawn per car, docs/closed-loop.md "Traffic").
  traffic_mix: standard
ego:
  route: [ramp, merge, hw_down]
  depart_lane: "0"
  depart_pos: 250
  depart_time: 30          # let the background traffic fill the road first
  depart_speed: 20
  desired_speed: 28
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
