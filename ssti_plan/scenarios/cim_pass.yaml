# The paper's Fig. 6 flow: a slower vehicle ahead, room to pass it before the exit.
name: cim-pass-slower-vehicle
description: >
  DARPA sample map, segment 6 (two lanes the same way, limit 20 mph = 8.9 m/s). A car 25 m
  ahead of the ego in 6.2 drives at a constant 2 m/s. With its speed assumed constant, the
  ego gets back in front of it with room before the exit (decision 4): it changes into 6.1,
  passes, changes back into 6.2 ahead of it and carries on to checkpoint 6.
  The ACC brakes for it before the pass (acc.engaged) but the CIM never decides to follow it.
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
end: {time_limit_s: 240}
expect:
  completed: true
  events_in_order: [pass, lane_change, lane_change, checkpoint, finish]
  events_absent: [collision, safe_stop, abort_pass, follow]
  max_collisions: 0
  max_road_violations: 0
