# Issue 15.4: gap acceptance before a pass: a fast car approaching from behind in the passing
# lane is waited for, not cut in front of.
name: cim-gap-pass-fast-rear
description: >
  DARPA sample map, segment 6 (two lanes the same way, limit 8.9 m/s). A car 25 m ahead of the
  ego in 6.2 drives at 2 m/s; a car in the passing lane 6.1 comes from about 75 m behind at
  16 m/s. Changing lanes now (about 3 s at 4 m/s) would leave it a gap it could only keep by
  braking harder than cim.max_cut_in_decel_mps2: the ego follows the slow car with the signal
  on, re-checks every tick, and passes once the fast car has gone by; then changes back in
  front of the slow car and carries on to checkpoint 6.
map: darpa_sample
mission: [6]
start: {waypoint: 6.2.5}
traffic:
  - kind: mover
    id: slow
    start: 6.2.5
    start_offset_m: 25
    via: [6.2.13]
    speed: [{t_s: 0, v_mps: 2.0}]
  - kind: mover
    id: fast
    start: 6.1.4
    start_offset_m: 8
    via: [6.1.13]
    speed: [{t_s: 0, v_mps: 16.0}]
end: {time_limit_s: 240}
expect:
  completed: true
  outcome: completed
  events_in_order: [follow, pass, lane_change, lane_change, checkpoint, finish]
  events_absent: [collision, safe_stop, abort_pass]
  max_collisions: 0
  max_road_violations: 0
