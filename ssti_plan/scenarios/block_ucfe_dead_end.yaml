# Issue 15: a barrier just after the exit into a one-lane dead end holding the goal.
name: block-ucfe-dead-end
description: >
  UC final-event map. The ego starts on 3.1.3 for checkpoint 75 (4.1.2, the end of the
  one-lane, one-way dead end 4.1, entered only from 3.1.6). A barrier stands on 4.1 8 m after
  its entry: the car turns in and stops behind it, inside the intersection. After
  stopped_lead_timeout_s it is a blockage; one lane and no opposing lane to turn into, so the
  CIM asks for a route around it at once: none exists (the goal is past the barrier) and the
  run ends, outcome unreachable (exit 3).
map: ucfe
mission: [75]
start: {waypoint: 3.1.3}
traffic:
  - kind: static
    id: barrier
    waypoint: 4.1.1
    offset_m: 8
    length_m: 1.0
    width_m: 4.0
end: {time_limit_s: 300}
expect:
  completed: false
  outcome: unreachable
  events_in_order: [turn, blocked, unreachable, end]
  events_absent: [collision]
  max_collisions: 0
  max_road_violations: 0
