# The paper's Fig. 4: a pre-planned route with a lane change, the CIM in the loop.
name: cim-route-lane-change
description: >
  DARPA sample map. The ego starts on 6.1.5 for checkpoint 6 (7.1.8): the route leaves
  segment 6 from lane 6.2 (6.2.13 -> 7.1.1), so it changes lanes on the way, as planned by
  Route Management (a lane-change edge) and driven by Basic Mobility. A parked car stands
  off the route (on 2.1), so the CIM runs every tick with nothing to decide but route
  following.
map: darpa_sample
mission: [6]
start: {waypoint: 6.1.5}
traffic:
  - kind: static
    id: parked_elsewhere
    waypoint: 2.1.3
end: {time_limit_s: 260}
expect:
  completed: true
  events_in_order: [lane_change, turn, checkpoint, finish]
  events_absent: [collision, safe_stop, pass, blocked, back_up, wait, k_turn, u_turn, reroute]
  max_collisions: 0
  max_road_violations: 0
