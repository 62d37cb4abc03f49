# A lead car at constant speed in the ego's lane: the ego follows it with ACC at the time gap.
name: follow-lead-car
description: >
  Sample map, lane 4.1: a car 30 m ahead drives at a constant 3 m/s (the limit is 10 mph,
  4.5 m/s). The ego catches up and follows it at d0 + h v (5 m + 1.8 s x 3 m/s = 10.4 m)
  until checkpoint 2. The controller's ACC engages on it (acc.engaged) and the CIM, with no
  other lane to pass in, decides to follow it (the decision event follow, tests/system/
  test_events.py); the order of the two is incidental.
map: darpa_sample
mission: [2]
start: {waypoint: 4.1.4}
traffic:
  - kind: mover
    id: lead
    start: 4.1.4
    start_offset_m: 30
    via: [4.1.7]
    speed: [{t_s: 0, v_mps: 3.0}]
end: {time_limit_s: 200}
expect:
  completed: true
  events_in_order: [acc.engaged, checkpoint]
  max_collisions: 0
