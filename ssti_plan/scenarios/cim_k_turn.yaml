# The paper's Figs. 7-9: the road one way is blocked; back up, 3-point (K) turn, reroute.
name: cim-k-turn-reroute
description: >
  DARPA sample map, segment 4 (New York Rd, one lane each way, centres 4.7 m apart: less
  than 2 R_min = 12 m). The ego starts on 4.1.5 heading south for checkpoint 13 (a parking
  spot in zone 14); a barrier blocks 4.1 40 m ahead. The CIM stops, backs up (nothing
  behind), re-checks, finds the opposing lane 4.2 clear, makes a multi-point turn into it,
  and asks for a new route excluding the blocked point; the new route goes north on 4.2
  and through 4.2.4 -> 13.1.8 to the zone.
map: darpa_sample
mission: [13]
start: {waypoint: 4.1.5}
traffic:
  - kind: static
    id: barrier
    waypoint: 4.1.5
    offset_m: 40
    length_m: 2.0
    width_m: 3.0
end: {time_limit_s: 400}
expect:
  completed: true
  events_in_order: [blocked, back_up, k_turn, reroute, checkpoint, finish]
  events_absent: [collision, safe_stop, u_turn]
  max_collisions: 0
  max_road_violations: 0
