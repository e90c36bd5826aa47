# Replay scenario (tests/replay/cut-in.case.yaml): a car in the right lane, just ahead of the ego
# and slower, is forced into the ego's lane at t = 4 s (a scripted cut-in), no background traffic.
# A copy of tests/sim/scenarios/cut-in.yaml, kept here so that tuning the sim tests does not
# change the golden record.
name: cut-in
sumo:
  network: ../../../networks/highway3/highway3.net.xml
  routes: []
  seed: 1
ego:
  route: [hw]
  depart_lane: "1"
  depart_pos: 100
  depart_time: 1
  depart_speed: 28
  desired_speed: 28
episode:
  duration_s: 16
  stop_on_collision: false
  vehicles:
    - {id: cutter, route: [hw], depart_lane: "0", depart_pos: 135, depart_time: 0,
       depart_speed: 22, max_speed: 22}
  events:
    - {time: 4, vehicle: cutter, action: change_lane, lane: 1, duration: 30}
