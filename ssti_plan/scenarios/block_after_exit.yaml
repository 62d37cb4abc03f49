# Issue 15: a barrier just after an intersection exit; the car must not follow it for ever.
name: block-after-exit
description: >
  DARPA sample map. The ego starts on 10.2.3 for checkpoint 13 (a spot in zone 14); the route
  turns left 10.2.4 -> 4.2.1 and goes north on 4.2. A barrier stands on 4.2 6 m after the
  entry 4.2.1, so the car stops behind it with its rear still in the intersection, where the
  CIM did not see it as a blockage: after stopped_lead_timeout_s at rest behind the stopped
  "lead" it is declared blocked; back up, K-turn into 4.1, reroute excluding the blocked point
  (via segment 10 and 3 to the zone).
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
  events_in_order: [turn, back_up, k_turn, reroute, checkpoint, finish]
  events_absent: [collision, safe_stop, unreachable]
  max_collisions: 0
  max_road_violations: 0
