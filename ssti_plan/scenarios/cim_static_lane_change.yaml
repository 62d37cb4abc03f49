# The paper's Fig. 5: a stationary obstacle in the lane the route exits from.
name: cim-static-lane-change
description: >
  DARPA sample map, segment 6 (Colorado Circle, two lanes the same way). The ego starts on
  6.2.5, the lane it must leave the segment from (6.2.13 -> 7.1.1); a parked car stands in
  6.2 at 6.2.6, 114 m ahead. The CIM changes into 6.1 (decision 2: the adjacent lane is free
  and there is room to pass and come back), drives past and changes back into 6.2 before the
  exit, then reaches checkpoint 6 (7.1.8).
map: darpa_sample
mission: [6]
start: {waypoint: 6.2.5}
traffic:
  - kind: static
    id: parked
    waypoint: 6.2.6
end: {time_limit_s: 240}
expect:
  completed: true
  events_in_order: [lane_change, lane_change, checkpoint, finish]
  events_absent: [collision, safe_stop, blocked]
  max_collisions: 0
  max_road_violations: 0
