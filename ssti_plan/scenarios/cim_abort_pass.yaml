# Decision 5: the vehicle being passed speeds up; no room any more: abort, pull back behind.
name: cim-abort-pass
description: >
  DARPA sample map, segment 6. As in cim_pass, a car 25 m ahead in 6.2 drives at 2 m/s and
  the CIM starts to pass it in 6.1; from t = 7 s it speeds up to 10 m/s (faster than the
  ego's 10 mph default limit: the mission is a checkpoint list, no MDF). With its new speed there is no room to get back in front before the exit:
  the CIM aborts the pass, stays slower than it, and changes back into 6.2 behind it once it
  is ahead, then carries on to checkpoint 6.
map: darpa_sample
mission: [6]
start: {waypoint: 6.2.5}
traffic:
  - kind: mover
    id: racer
    start: 6.2.5
    start_offset_m: 25
    via: [6.2.13, 7.1.12]
    speed: [{t_s: 0, v_mps: 2.0}, {t_s: 7, v_mps: 2.0}, {t_s: 10, v_mps: 10.0}]
end: {time_limit_s: 240}
expect:
  completed: true
  events_in_order: [pass, lane_change, abort_pass, lane_change, checkpoint, finish]
  events_absent: [collision, safe_stop]
  max_collisions: 0
  max_road_violations: 0
