# The embedded default: DARPA's sample mission (18 checkpoints) on the DARPA sample RNDF.
# Turns, stop signs, a lane change on segment 6 and two parking spots (in forward, out in
# reverse). `ssti-plan run` with no scenario drives this.
name: darpa-sample-mission
description: >
  The DARPA Urban Challenge sample MDF (rev 1.4) on the sample RNDF (rev 1.5): 18 checkpoints
  in order, MDF speed limits, every stop sign on the route, parking in zone 14.
map: darpa_sample
mission: darpa_sample_mdf
end: {time_limit_s: 2400}
expect:
  completed: true
  min_checkpoints: 18
  events_in_order: [stop_sign, checkpoint, turn, lane_change, spot, gear, finish]
  max_collisions: 0
  max_road_violations: 0
