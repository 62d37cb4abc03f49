# Decision 6 with a road wide enough for a U-turn (for this vehicle): one move, no cusps.
name: cim-u-turn-reroute
description: >
  As cim_k_turn (DARPA sample map, 4.1 blocked 40 m after 4.1.5, checkpoint 13), driven by a
  small utility vehicle (2.8 m x 1.3 m, wheelbase 1.8 m, R_min 2.0 m): the furthest opposing
  lane (4.2, 4.7 m away) is at least 2 R_min away, so the CIM asks for a U-turn, and the
  one-phase OCP is feasible in the road rectangle. Then the reroute as in cim_k_turn. (No
  road on the two maps is wide enough for a U-turn of the 4.8 m default car without crossing
  a median: the DARPA lanes are at most 4.9 m apart where the ground between is drivable.)
map: darpa_sample
mission: [13]
start: {waypoint: 4.1.5}
config:  # in this order: each override is validated on its own
  vehicle.rear_overhang_m: 0.4
  vehicle.wheelbase_m: 1.8
  vehicle.length_m: 2.8
  vehicle.width_m: 1.3
  vehicle.min_turn_radius_m: 2.0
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
  events_in_order: [blocked, back_up, u_turn, reroute, checkpoint, finish]
  events_absent: [collision, safe_stop, k_turn]
  max_collisions: 0
  max_road_violations: 0
