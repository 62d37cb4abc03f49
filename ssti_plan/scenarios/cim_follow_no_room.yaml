# Decision 4, the other branch: a slower vehicle too close to the exit to pass it.
name: cim-follow-no-room
description: >
  DARPA sample map, segment 6. The ego starts on 6.2.8, about 60 m before the exit
  6.2.13 -> 7.1.1; a car 15 m ahead in 6.2 drives at 2.5 m/s and turns off at the same exit.
  Passing it (and getting back in front before the exit, at constant speed) needs more than
  the distance left, so the CIM follows it with ACC; no lane change.
map: darpa_sample
mission: [6]
start: {waypoint: 6.2.8}
traffic:
  - kind: mover
    id: slow
    start: 6.2.8
    start_offset_m: 15
    via: [6.2.13, 7.1.12]
    speed: [{t_s: 0, v_mps: 2.5}]
end: {time_limit_s: 260}
expect:
  completed: true
  events_in_order: [follow, turn, checkpoint, finish]
  events_absent: [collision, safe_stop, pass, lane_change]
  max_collisions: 0
  max_road_violations: 0
