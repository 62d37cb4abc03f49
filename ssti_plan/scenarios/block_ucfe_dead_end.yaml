# Issue 15: a barrier just after the exit into a one-lane dead end holding the goal.
name: block-ucfe-dead-end
description: >
  UC final-event map. The ego starts on 3.1.3 for checkpoint 75 (4.1.2, the end of the
  one-lane, one-way dead end 4.1, entered only from 3.1.6). A barrier stands on 4.1 8 m after
  its entry. The CIM sees the road after the exit blocked before turning in (a one-lane dead
  end: no lane to pass in, no room to turn, no way out in reverse), stops short of the exit
  and asks for a route around it: none exists (the goal is past the barrier) and the run
  ends, outcome unreachable (exit 3), with the car still on 3.1.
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
  events_in_order: [blocked, unreachable, end]
  events_absent: [collision, turn]
  max_collisions: 0
  max_road_violations: 0
