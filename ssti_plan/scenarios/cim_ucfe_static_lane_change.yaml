# Fig. 5 on the UC final-event map: a parked car in the exit lane of a two-lane road.
name: cim-ucfe-static-lane-change
description: >
  UC final-event map, segment 6 (6.1 and 6.2 the same way; the route leaves from 6.2 at
  6.2.10 -> 13.1.1). A parked car stands in 6.2 at 6.2.4; 6.1 is free and long enough
  (to 6.1.6) to pass it and come back: lane change out, past, lane change back, then
  checkpoint 4 (13.1.2).
map: ucfe
mission: [4]
start: {waypoint: 6.2.2}
traffic:
  - kind: static
    id: parked
    waypoint: 6.2.4
end: {time_limit_s: 240}
expect:
  completed: true
  events_in_order: [lane_change, lane_change, checkpoint, finish]
  events_absent: [collision, safe_stop, blocked]
  max_collisions: 0
  max_road_violations: 0
