# Decision 6's re-check: too close to change lanes; back up; the other lane is reachable now.
name: cim-backup-finds-lane
description: >
  DARPA sample map, segment 6. The ego stands on 6.2.5 with a parked car 7 m in front of its
  bumper, in the lane it must exit from; 6.1 is free but a lane change needs 12 m (plus a
  2 m margin) before the obstacle: every lane is blocked for the ego. Nothing is behind, so
  it backs up 6 m, re-checks, finds 6.1 reachable, changes into it, drives past and back
  into 6.2, and reaches checkpoint 6.
map: darpa_sample
mission: [6]
start: {waypoint: 6.2.5}
traffic:
  - kind: static
    id: parked
    waypoint: 6.2.5
    offset_m: 13.05
end: {time_limit_s: 260}
expect:
  completed: true
  events_in_order: [blocked, back_up, lane_change, lane_change, checkpoint, finish]
  events_absent: [collision, safe_stop, k_turn, u_turn]
  max_collisions: 0
  max_road_violations: 0
