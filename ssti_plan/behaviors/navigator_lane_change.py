"""The Navigator's obstacle lane changes and passes (a part of
:class:`~ssti_plan.behaviors.navigator.Navigator`): the NMPC lane change planned into a
passing lane or back (spliced to the route from where it ends), its receding-horizon ticks,
and a change that could not be planned (issue 15.4: never a stand in a live lane; retried,
given up after ``max_lane_change_failures``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from maneuvers import LaneChangeConfig
from ssti_plan.behaviors.lane_change import LaneChangeBehavior, LaneChangeTarget
from ssti_plan.behaviors.navigator_replan import Replans
from ssti_plan.behaviors.navigator_types import NavOutput, _Active, _boxes
from ssti_plan.behaviors.receding import RecedingStats, Refinement
from ssti_plan.behaviors.result import BehaviorPlan
from ssti_plan.behaviors.runs import splice, trim_head
from ssti_plan.cim import CimEgo, CimMode, Decision, lane_room_m, station_on
from ssti_plan.cim.lanes import room_to_exit
from ssti_plan.drive_plan import DrivePlan
from ssti_plan.messages import BehaviorKind, EgoState, Event, TurnSignal


class LaneChanges(Replans):
    """The lane-change steps of the Navigator (its state: the NMPC behaviour and its
    configs, the lanes no change could be planned into, the failures in a row)."""

    retry_s: float
    max_lane_change_failures: int
    _lane_change: LaneChangeBehavior | None
    _lane_change_config: LaneChangeConfig | None
    _receding_config: LaneChangeConfig | None | bool
    _unplannable: dict[Any, tuple[float, float]]

    @property
    def lane_change(self) -> LaneChangeBehavior:
        if self._lane_change is None:  # built on first use: most missions never need it
            self._lane_change = LaneChangeBehavior(self.vehicle, self.paths,
                                                   self._lane_change_config,
                                                   receding=self._receding_config)
        return self._lane_change

    def _lane_change_plan(self, d: Decision, ego: EgoState, cim_ego: CimEgo,
                          tracks: Sequence[Any], done_cps: int, events: list[Event],
                          where: str) -> NavOutput:
        order = d.lane_change
        assert order is not None and d.target_lane is not None
        a, b = self.mlr[cim_ego.lane].lane, self.mlr[d.target_lane].lane
        if a is None or b is None:
            return self._fail(ego, "lane change outside a lane", events, where)
        v = abs(ego.v_mps)
        cap = self.paths.speed_limit(a.segment)
        if d.speed_cap_mps is not None:  # a slow return: driven at its speed
            cap = v = min(cap, d.speed_cap_mps)
        length = max(order.end_s_m - station_on(self.mlr, order.from_lane, order.start_s_m,
                                                order.to_lane), self.params.min_lane_change_m)
        into_passing = d.state.mode in (CimMode.AVOID, CimMode.PASS)
        boxes = _boxes(tracks, ego, 90.0)
        s_b = station_on(self.mlr, cim_ego.lane, cim_ego.s_m, d.target_lane)
        if into_passing:
            room = lane_room_m(self.mlr, d.target_lane, s_b)
            target = LaneChangeTarget(a, b, order.side, length, max(v, min(cap, 4.0)), cap,
                                      continue_m=max(room - length, 20.0),
                                      label="pass" if d.kind is BehaviorKind.PASS
                                      else "obstacle")
            res = self.lane_change.plan(target, ego, boxes)
            if not res.success:
                return self._lane_change_failed(d, ego, res.message, events, where, done_cps,
                                                returning=False)
            self._started(d, res, final=False)
            return NavOutput(plan=DrivePlan(res.runs, self.plan.route), final=False,
                             signal=d.signal)
        # back into the home lane / toward the exit lane: splice the route from the end pose
        path_b, _ = self.paths.lane_path(b)
        s_end = path_b.project(*self.mlr[d.target_lane].polyline.point_at(s_b)).s_m + length
        # the route joins 3 m on, or before the exit when that is nearer (a slow return just
        # before it: joined past it, the route went round the block and back). Near the exit
        # (the join within three smoothing widths of it) the route is planned from further
        # back and driven from the join on: a plan starts pinned to its raw points over three
        # smoothing widths, and one from a pose 0.5 m before a right turn bent it to R 4.8 m
        # (R_min 6 m; DARPA sample 1.2.4 -> 3.1.1)
        to_exit = room_to_exit(self.mlr, d.target_lane, s_b) - length
        on = min(3.0, max(to_exit - 0.5, 0.0))
        pin = 3.0 * self.paths.params.smooth_sigma_m + 0.5
        lead = pin if to_exit - on < pin else 0.0
        x, y, yaw, _ = path_b.sample(s_end + on - lead)
        fwd = self._route_from((x, y, yaw), done_cps)
        cont_to = None
        if fwd is not None:
            cont_to = path_b.project(float(fwd.runs[0].path.x_m[0]),
                                     float(fwd.runs[0].path.y_m[0])).s_m + lead
        target = LaneChangeTarget(a, b, order.side, length, max(v, min(cap, 4.0)), cap,
                                  continue_m=20.0, continue_to_s_m=cont_to, label="return")
        res = self.lane_change.plan(target, ego, boxes)
        if not res.success:
            return self._lane_change_failed(d, ego, res.message, events, where, done_cps,
                                            returning=True)
        if fwd is None:
            self._started(d, res, final=True)
            return NavOutput(plan=DrivePlan(res.runs, self.plan.route), final=True,
                             signal=d.signal)
        if lead > 0.0:  # driven from where the change's run ends
            first = fwd.runs[0]
            xe, ye = float(res.runs[-1].path.x_m[-1]), float(res.runs[-1].path.y_m[-1])
            fwd = DrivePlan((trim_head(first, first.path.project(xe, ye).s_m),)
                            + fwd.runs[1:], fwd.route)
        plan = splice(res.runs, fwd, self.paths, cap, self.paths.params.lat_accel_mps2)
        self._started(d, res, final=True)
        return NavOutput(plan=plan, final=True, signal=d.signal)

    def refine(self, ego: EgoState, tracks: Sequence[Any], run: Any,
               s_run_m: float) -> Refinement | None:
        """The receding tick of the lane change being driven (``behaviors.receding``): the
        run to hand to the controller, or None (no lane change in progress, or it keeps its
        run)."""
        lc = self._lane_change
        if lc is None or lc.receding is None:
            return None
        return lc.receding.refine(ego, _boxes(tracks, ego, 90.0), run, s_run_m)

    @property
    def receding_stats(self) -> RecedingStats | None:
        lc = self._lane_change
        return None if lc is None or lc.receding is None else lc.receding.stats

    def _started(self, d: Decision, res: BehaviorPlan, final: bool) -> None:
        key = (d.kind, None if d.target_lane is None else self.mlr[d.target_lane].lane,
               d.state.mode)
        self.active = _Active(key=key, runs=len(res.runs), final=final)
        self.active.timings.append((res.detail, res.solve_time_s))
        self.lane_change_failures = 0

    def _changing(self) -> bool:
        """Whether the lower nodes drive a lane change the CIM ordered (its plan was made)."""
        k = self.active.key
        return (bool(k) and k[0] in (BehaviorKind.CHANGE_LANE, BehaviorKind.PASS)
                and self.active.failed_at_s is None and self.active.runs > 0)

    def _lane_change_failed(self, d: Decision, ego: EgoState, message: str,
                            events: list[Event], where: str, done_cps: int,
                            returning: bool) -> NavOutput:
        """A lane change that could not be planned never leaves the car standing in a live
        lane (issue 15.4, the Stanford traffic-circle livelock: the same change back was
        solved from the same standing pose, and failed, hundreds of times). At rest before an
        obstacle (not a change back) it is the safe stop, retried after ``retry_s``;
        otherwise the car drives on with its current plan (stays in the passing lane, follows
        its lead) and the change is re-checked (gap) and retried after ``retry_s``, further
        along; after ``max_lane_change_failures`` failures in a row the change is given up:
        the rest of the mission is planned from the car's pose (new route and MLR, the CIM
        starts afresh), so the car carries on in the lane it is in."""
        key = (d.kind, None if d.target_lane is None else self.mlr[d.target_lane].lane,
               d.state.mode)
        self.lane_change_failures = (self.lane_change_failures + 1
                                     if key == self._failed_change else 1)
        self._failed_change = key
        given_up = self.lane_change_failures >= self.max_lane_change_failures
        if abs(ego.v_mps) <= self.params.stopped_mps and not returning:
            if given_up and key[1] is not None:
                # the same problem from the same pose fails the same way: the lane counts
                # as blocked from here (the CIM escalates: back up, turn around, reroute)
                self._unplannable[key[1]] = (ego.x_m, ego.y_m)
                self.lane_change_failures = 0
                message += f"; lane {key[1]} counts as blocked from here"
            return self._fail(ego, message, events, where)
        if given_up:
            out = self._replan_from_pose(ego, done_cps, events, where,
                                         f"lane change given up after "
                                         f"{self.lane_change_failures} failed plans "
                                         f"({message}): the mission goes on from this lane")
            if out is not None:
                return out
        self.active = _Active(key=key, failed_at_s=ego.t_s, soft=True)
        events.append(Event(ego.t_s, "lane_change_failed", where,
                            f"{message}: driving on, retry in {self.retry_s:.1f} s"))
        return NavOutput(failed=True, signal=None if d.signal is TurnSignal.OFF else d.signal)
