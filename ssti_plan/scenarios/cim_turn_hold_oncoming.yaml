# Issue 15.5: a car that starts moving while the ego makes its K-turn: hold at a cusp.
name: cim-turn-hold-oncoming
description: >
  As cim_k_turn (DARPA sample map, 4.1 blocked 40 m after 4.1.5, checkpoint 13): stop, back up,
  multi-point turn into 4.2. A car parked in 4.2 about 100 m up the road starts at t = 26 s,
  while the ego is in its first move, and comes down 4.2 at 8 m/s. Re-checking the turn area
  every tick, the CIM sees it will arrive before the remaining moves are done: the ego holds
  (speed 0) at the next cusp where it leaves the mover's lane free (the end of a reverse
  move), lets it pass, then makes the remaining moves and reroutes.
map: darpa_sample
mission: [13]
start: {waypoint: 4.1.5}
traffic:
  - kind: static
    id: barrier
    waypoint: 4.1.5
    offset_m: 40
    length_m: 2.0
    width_m: 3.0
  - kind: mover
    id: oncoming
    start: 4.2.2
    start_offset_m: 25
    via: [4.2.7]
    speed: [{t_s: 0, v_mps: 0.0}, {t_s: 26, v_mps: 0.0}, {t_s: 27, v_mps: 8.0}]
end: {time_limit_s: 400}
expect:
  completed: true
  outcome: completed
  events_in_order: [blocked, back_up, k_turn, turnaround_plan, turn_hold, turn_resume, reroute, checkpoint, finish]
  events_absent: [collision, safe_stop]
  max_collisions: 0
  max_road_violations: 0
