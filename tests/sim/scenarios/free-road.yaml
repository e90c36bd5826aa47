# Closed-loop test: an empty highway; the ego must hold its lane and its desired speed.
name: free-road
sumo:
  network: ../../../networks/highway3/highway3.net.xml
  routes: []
  seed: 1
  fcd_output: false
ego:
  route: [hw]
  depart_lane: "1"
  depart_pos: 100
  depart_time: 0
  depart_speed: 30
  desired_speed: 30
episode:
  duration_s: 20
