# Closed-loop test: a background car is moved onto the ego's side at t = 5 s; our oriented-box
# check must report the collision (SUMO misses such side-swipes).
name: overlap
sumo:
  network: ../../../networks/highway3/highway3.net.xml
  routes: []
  seed: 1
  fcd_output: false
ego:
  route: [hw]
  depart_lane: "1"
  depart_pos: 100
  depart_time: 1
  depart_speed: 25
  desired_speed: 25
episode:
  duration_s: 8
  vehicles:
    - {id: swiper, route: [hw], depart_lane: "2", depart_pos: 60, depart_time: 0,
       depart_speed: 25, max_speed: 25}
  events:
    - {time: 5, vehicle: swiper, action: overlap_ego}
