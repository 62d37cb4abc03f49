# Decision 6 with an approaching vehicle in the opposing lane: wait until it has passed.
name: cim-wait-for-oncoming
description: >
  As cim_k_turn (DARPA sample map, 4.1 blocked 40 m after 4.1.5, checkpoint 13), with a car
  coming north in the opposing lane 4.2 at 4 m/s. When the CIM is ready to turn, the car
  would reach the turn area within 8 s: it waits, then makes the multi-point turn once the
  car has gone past, and reroutes.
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
  - kind: mover
    id: oncoming
    start: 4.2.2
    start_offset_m: 25
    via: [4.2.7]
    speed: [{t_s: 0, v_mps: 4.0}]
end: {time_limit_s: 400}
expect:
  completed: true
  events_in_order: [blocked, back_up, wait, k_turn, reroute, checkpoint, finish]
  events_absent: [collision, safe_stop]
  max_collisions: 0
  max_road_violations: 0
