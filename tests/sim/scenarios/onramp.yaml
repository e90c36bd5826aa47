# Closed-loop test: the ego enters from the on-ramp and must merge before the acceleration lane
# ends (x = 1100) to stay on its route ramp -> merge -> hw_down.
name: onramp
sumo:
  network: ../../../networks/onramp/onramp.net.xml
  routes: [../../../networks/onramp/onramp.rou.xml]
  seed: 3
  fcd_output: false
ego:
  route: [ramp, merge, hw_down]
  depart_lane: "0"
  depart_pos: 250
  depart_time: 30
  depart_speed: 20
  desired_speed: 28
episode:
  duration_s: 35
