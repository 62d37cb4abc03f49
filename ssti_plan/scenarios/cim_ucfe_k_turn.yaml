# Figs. 7-9 on the UC final-event map: one lane each way, blocked; K-turn; reroute.
name: cim-ucfe-k-turn-reroute
description: >
  UC final-event map, segment 24 (one lane each way, 4.3 m apart). The ego starts on 24.1.2
  for checkpoint 23 (15.2.4; the planned route goes on along 24.1, 1.5 km); a barrier blocks
  24.1 30 m after 24.1.3. The CIM stops, backs up, makes a multi-point turn into 24.2 and
  reroutes excluding the blocked point: the new route is 258 m long.
map: ucfe
mission: [23]
start: {waypoint: 24.1.2}
traffic:
  - kind: static
    id: barrier
    waypoint: 24.1.3
    offset_m: 30
    length_m: 2.0
    width_m: 3.0
end: {time_limit_s: 300}
expect:
  completed: true
  events_in_order: [blocked, back_up, k_turn, reroute, checkpoint, finish]
  events_absent: [collision, safe_stop, u_turn]
  max_collisions: 0
  max_road_violations: 0
