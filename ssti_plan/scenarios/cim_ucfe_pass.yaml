# Fig. 6's flow on the UC final-event map: pass a slower car on the two-lane road.
name: cim-ucfe-pass
description: >
  UC final-event map, segment 6. A car 25 m ahead of the ego in 6.2 drives at 2 m/s to the
  exit; the ego passes it in 6.1 (room before 6.1 ends at 6.1.6) and changes back in front
  of it, then reaches checkpoint 4 (13.1.2).
  The ACC brakes for it before the pass (acc.engaged) but the CIM never decides to follow it.
map: ucfe
mission: [4]
start: {waypoint: 6.2.2}
traffic:
  - kind: mover
    id: slow
    start: 6.2.2
    start_offset_m: 25
    via: [6.2.10, 13.1.3]
    speed: [{t_s: 0, v_mps: 2.0}]
end: {time_limit_s: 240}
expect:
  completed: true
  events_in_order: [pass, lane_change, lane_change, checkpoint, finish]
  events_absent: [collision, safe_stop, abort_pass, follow]
  max_collisions: 0
  max_road_violations: 0
