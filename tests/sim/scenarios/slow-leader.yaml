# Closed-loop test: a slow car (15 m/s) ahead in the ego's lane, the left lane free: the ego
# changes lane and passes.
name: slow-leader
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
  desired_speed: 30
episode:
  duration_s: 30
  vehicles:
    - {id: slow, route: [hw], depart_lane: "1", depart_pos: 160, depart_time: 0,
       depart_speed: 15, max_speed: 15}
