# Issue 15: a closure across every lane of a two-way road, the goal only reachable through it.
name: block-closure-unreachable
description: >
  DARPA sample map, segment 4 (one lane each way). The ego starts on 4.2.1 heading north for
  checkpoint 10 (4.2.2); a closure (two barriers, one per lane) crosses the whole road 60 m
  ahead. 4.2 is only entered at 4.2.1 and 4.2.5, so with the blocked point 4.2.2 excluded no
  route reaches the checkpoint. The CIM stops, backs up, judges the half of the closure in
  4.1 part of the blockage (not traffic to wait for), asks Route Management before turning
  around, finds no route and the run ends: outcome unreachable (exit 3), well before the
  time limit.
map: darpa_sample
mission: [10]
start: {waypoint: 4.2.1}
traffic:
  - kind: static
    id: closure_east
    waypoint: 4.2.1
    offset_m: 60
    length_m: 1.0
    width_m: 4.4
  - kind: static
    id: closure_west
    waypoint: 4.2.1
    offset_m: 60
    lateral_m: 4.4
    length_m: 1.0
    width_m: 4.4
end: {time_limit_s: 300}
expect:
  completed: false
  outcome: unreachable
  events_in_order: [blocked, back_up, unreachable, end]
  events_absent: [collision, wait]
  max_collisions: 0
