# Issue 15: the standard road block, a closure across both lanes of a two-way road.
name: block-ucfe-closure
description: >
  UC final-event map, segment 24 (one lane each way, 4.3 m apart). The ego starts on 24.1.2
  for checkpoint 23 (15.2.4); a closure (two barriers, one per lane) crosses the road 30 m
  after 24.1.3. The half of it in the opposing lane 24.2 stands abreast the blockage: it is
  the blockage itself, not traffic to wait for (it used to make the car wait for ever). Stop,
  back up, K-turn into 24.2 short of the closure, reroute excluding the blocked point.
map: ucfe
mission: [23]
start: {waypoint: 24.1.2}
traffic:
  - kind: static
    id: closure_east
    waypoint: 24.1.3
    offset_m: 30
    length_m: 1.0
    width_m: 4.2
  - kind: static
    id: closure_west
    waypoint: 24.1.3
    offset_m: 30
    lateral_m: 4.2
    length_m: 1.0
    width_m: 4.2
end: {time_limit_s: 300}
expect:
  completed: true
  outcome: completed
  events_in_order: [blocked, back_up, k_turn, reroute, checkpoint, finish]
  events_absent: [collision, wait, unreachable]
  max_collisions: 0
  max_road_violations: 0
