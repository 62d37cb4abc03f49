# Issue 15: a barrier just after an intersection exit; the car must not follow it for ever.
name: block-after-exit
description: >
  DARPA sample map. The ego starts on 10.2.3 for checkpoint 13 (a spot in zone 14); the route
  turns left 10.2.4 -> 4.2.1 and goes north on 4.2. A barrier stands on 4.2 6 m after the
  entry 4.2.1: turning in would leave the car behind it with its rear in the intersection.
  The CIM sees the road after the exit blocked before the turn, stops short of the exit and
  asks for a route avoiding the blocked point (on along segment 10 and round by 13 to the
  zone), without entering 4.2. (It used to turn in, follow the barrier as a stopped lead
  for ever; then, with the stopped-lead timeout, back up and K-turn in the intersection.)
map: darpa_sample
mission: [13]
start: {waypoint: 10.2.3}
traffic:
  - kind: static
    id: barrier
    waypoint: 4.2.1
    offset_m: 6
    length_m: 1.0
    width_m: 3.0
end: {time_limit_s: 500}
expect:
  completed: true
  outcome: completed
  events_in_order: [blocked, reroute, checkpoint, finish]
  events_absent: [collision, safe_stop, unreachable, back_up, k_turn]
  max_collisions: 0
  max_road_violations: 0
