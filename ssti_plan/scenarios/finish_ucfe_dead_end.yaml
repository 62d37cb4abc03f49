# Issue 15.6: the mission's last checkpoint at the end of a dead end.
name: finish-ucfe-dead-end
description: >
  UC final-event map. The ego starts on 3.1.3 for checkpoint 75 (4.1.2, the last waypoint of
  the one-lane, one-way dead end 4.1, which has no exit). The finish used to put the front
  bumper 1 m past the checkpoint, that is past the end of the lane (a road violation on every
  full UCFE mission). Now the finish stops the bumper short of the lane's end; the checkpoint
  still counts (from half a metre before it).
map: ucfe
mission: [75]
start: {waypoint: 3.1.3}
end: {time_limit_s: 200}
expect:
  completed: true
  events_in_order: [turn, checkpoint, finish]
  max_collisions: 0
  max_road_violations: 0
