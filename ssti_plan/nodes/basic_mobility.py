"""Basic Mobility: drives the CIM's behaviour along the drive plan.

It holds the drive plan (the Route Segment List: the runs ahead, each with its lanes and
waypoints), tracks where the car is on the current run, and owns the stop-and-go logic:

* stop signs: the car stops with its front bumper ``stop_margin_m`` before the line, waits
  ``stop_hold_s``, then goes (a ``stop_sign`` event records how far before the line it stopped);
* the end of a run (a cusp into reverse out of a parking spot, the last reverse move, the
  finish): stop there, shift, start the next run (``gear`` events);
* the finish: the front bumper ``finish_past_m`` past the last checkpoint; a plan that is not
  ``final`` (a behaviour of the CIM: a turnaround, a lane change into a passing lane) ends
  with a hold at its end instead, and the CIM hands over the next plan.

It emits the events of the run as the car passes its marks (``turn``, ``lane_change``,
``checkpoint``, ``u_turn``, ``spot``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ssti_plan.drive_plan import DrivePlan, DriveRun, Mark
from ssti_plan.messages import Event, Gear


@dataclass(frozen=True)
class MobilityParams:
    """stop_margin_m: front bumper to stop line when stopped [m]; stop_hold_s: wait at a stop
    sign [s]; shift_hold_s: wait at a cusp before shifting [s]; finish_past_m: front bumper
    past the final checkpoint [m]; spot_margin_m: front bumper to the end of a parking spot
    [m]; stopped_mps: standstill threshold [m/s]; stop_tolerance_m: a stop counts within this
    of its target [m]; end_margin_m: front bumper to the end of a dead-end lane, or to the
    stop line of the final checkpoint, at the finish [m] (less than the half metre from
    which a checkpoint counts)."""

    stop_margin_m: float = 0.5
    stop_hold_s: float = 1.0
    shift_hold_s: float = 0.5
    finish_past_m: float = 1.0
    spot_margin_m: float = 0.3
    stopped_mps: float = 0.05
    stop_tolerance_m: float = 1.0
    end_margin_m: float = 0.3


@dataclass(frozen=True)
class StopTarget:
    """Where the rear axle must stop (station on the current run) and why."""

    s_m: float
    kind: str  # "stop_sign", "cusp", "finish", "hold"
    label: str
    line_s_m: float  # the line / point the front bumper is measured against


@dataclass
class _RunState:
    served_stops: set[int] = field(default_factory=set)
    passed_marks: set[int] = field(default_factory=set)
    ended_marks: set[int] = field(default_factory=set)
    stopped_since_s: float | None = None
    cut_s_m: float | None = None  # the run ends here (the safety monitor stopped the move)


class BasicMobility:
    """Progress along a :class:`DrivePlan`."""

    def __init__(self, plan: DrivePlan, front_offset_m: float,
                 params: MobilityParams = MobilityParams(), final: bool = True) -> None:
        self.plan = plan
        self.final = final
        self.front_offset_m = front_offset_m
        self.params = params
        self.run_index = 0
        self._state = _RunState()
        self.done = False
        self.held = False  # standing at the end of a non-final plan
        self.checkpoints_reached: list[str] = []

    @property
    def run(self) -> DriveRun:
        return self.plan.runs[self.run_index]

    @property
    def is_last_run(self) -> bool:
        return self.run_index == len(self.plan.runs) - 1

    def _front(self, s_rear_m: float) -> float:
        # in reverse the rear bumper leads, but marks in reverse runs are not measured
        return s_rear_m + (self.front_offset_m if self.run.gear is not Gear.REVERSE else 0.0)

    def stop_target(self, s_rear_m: float) -> StopTarget | None:
        """The next stop on the current run ahead of the car."""
        p = self.params
        run = self.run
        finishing = self.is_last_run and self.final
        cp = run.marks_of("checkpoint")
        line = cp[-1].s_m if cp else run.path.length_m
        for k, m in enumerate(run.marks):
            if m.kind != "stop_sign" or k in self._state.served_stops:
                continue
            if finishing and abs(m.s_m - line) < 1.0:
                continue  # the stop line of the final checkpoint: the finish stops there
            target = m.s_m - self.front_offset_m - p.stop_margin_m
            if target >= s_rear_m - p.stop_tolerance_m:
                return StopTarget(max(target, 0.0), "stop_sign", m.label, m.s_m)
        end = run.path.length_m
        if self._state.cut_s_m is not None:
            end = min(end, self._state.cut_s_m)
        if self.is_last_run and not self.final:
            return StopTarget(end, "hold", "end", end)
        if self.is_last_run:
            target = min(line - self.front_offset_m + p.finish_past_m, end)
            # the front bumper stays on the road: short of a dead end's end, and behind a stop
            # line at the final checkpoint (a checkpoint counts from half a metre before it)
            target = min(target, end + run.room_after_m - self.front_offset_m - p.end_margin_m)
            for m in run.marks_of("stop_sign"):
                if abs(m.s_m - line) < 1.0:
                    target = min(target, m.s_m - self.front_offset_m - p.end_margin_m)
            return StopTarget(max(target, 0.0), "finish", cp[-1].label if cp else "end", line)
        nxt = self.plan.runs[self.run_index + 1]
        if run.gear is Gear.DRIVE and nxt.gear is Gear.REVERSE and not run.marks_of("turnaround"):
            # the end of a parking spot: the front bumper stops at the spot's end
            target = end - self.front_offset_m - p.spot_margin_m
            return StopTarget(max(target, 0.0), "cusp", "spot", end)
        return StopTarget(end, "cusp", "gear", end)

    def replace_run(self, run: DriveRun) -> None:
        """The current run refined in place (``behaviors.runs.patch_run``: same gear, marks in
        the same order, so the passed and served marks keep their indices)."""
        old = self.run
        if run.gear is not old.gear or len(run.marks) != len(old.marks):
            raise ValueError("replace_run: the refined run must keep the gear and the marks")
        runs = list(self.plan.runs)
        runs[self.run_index] = run
        self.plan = DrivePlan(tuple(runs), self.plan.route)

    def cut_short(self, s_rear_m: float) -> bool:
        """End the current run where the car stands (``s_rear_m``): the safety monitor stopped
        a move (a back-up, a turnaround move) short of an object it did not plan for; the
        move counts as driven, and the plan goes on with the next run (or, at a non-final
        plan's end, holds there and the CIM decides afresh). Only runs with no stop sign or
        checkpoint left are cut (a lane run's obstacles are the CIM's business); returns
        whether it was cut."""
        run = self.run
        for k, m in enumerate(run.marks):
            if m.kind in ("stop_sign", "checkpoint") and k not in self._state.passed_marks:
                return False
        if self.is_last_run and self.final:
            return False
        self._state.cut_s_m = max(min(s_rear_m, run.path.length_m), 0.0)
        return True

    def update(self, t_s: float, s_rear_m: float, v_mps: float) -> tuple[list[Event], bool]:
        """Advance the state; returns the new events and whether a new run starts now."""
        if self.done:
            return [], False
        events: list[Event] = []
        run = self.run
        front = self._front(s_rear_m)
        st = self._state
        for k, m in enumerate(run.marks):
            if k not in st.passed_marks and self._passed(m, s_rear_m, front):
                st.passed_marks.add(k)
                if m.kind == "checkpoint":
                    self.checkpoints_reached.append(m.label)
                    events.append(Event(t_s, "checkpoint", m.label))
                elif m.kind in ("turn", "lane_change", "u_turn"):
                    detail = m.side or ""
                    events.append(Event(t_s, m.kind, m.label, detail))
                elif m.kind == "spot":
                    events.append(Event(t_s, "spot", m.label, "in"))
            if m.end_s_m is not None and k in st.passed_marks and k not in st.ended_marks \
                    and s_rear_m >= m.end_s_m:
                st.ended_marks.add(k)
                events.append(Event(t_s, f"{m.kind}_done", m.label))
        stop = self.stop_target(s_rear_m)
        stopped = abs(v_mps) <= self.params.stopped_mps
        new_run = False
        if stop is not None and stopped and s_rear_m >= stop.s_m - self.params.stop_tolerance_m:
            if st.stopped_since_s is None:
                st.stopped_since_s = t_s
                if stop.kind == "stop_sign":
                    gap = stop.line_s_m - (s_rear_m + self.front_offset_m)
                    events.append(Event(t_s, "stop_sign", stop.label, f"{gap:.2f} m before line"))
            held = t_s - st.stopped_since_s
            if stop.kind == "stop_sign" and held >= self.params.stop_hold_s:
                k = next(i for i, m in enumerate(run.marks)
                         if m.kind == "stop_sign" and m.label == stop.label
                         and i not in st.served_stops)
                st.served_stops.add(k)
                st.stopped_since_s = None
            elif stop.kind == "cusp" and held >= self.params.shift_hold_s:
                self._close_marks(t_s, events)  # a move that ends on its cusp has ended
                self.run_index += 1
                self._state = _RunState()
                new_run = True
                events.append(Event(t_s, "gear", str(self.run.gear), stop.label))
            elif stop.kind == "finish":
                self._close_marks(t_s, events)
                self.done = True
                events.append(Event(t_s, "finish", stop.label))
        elif not stopped:
            st.stopped_since_s = None
        if stop is not None and stop.kind == "hold" and stopped and \
                s_rear_m >= stop.s_m - self.params.stop_tolerance_m:
            self.held = True
        return events, new_run

    def _close_marks(self, t_s: float, events: list[Event]) -> None:
        """``*_done`` for the marks begun on this run whose end the car stopped within the
        stop tolerance of (a move stops on its cusp, possibly a few centimetres short)."""
        st = self._state
        for k, m in enumerate(self.run.marks):
            if m.end_s_m is not None and k in st.passed_marks and k not in st.ended_marks:
                st.ended_marks.add(k)
                events.append(Event(t_s, f"{m.kind}_done", m.label))

    @staticmethod
    def _passed(m: Mark, s_rear_m: float, front_m: float) -> bool:
        if m.kind in ("checkpoint", "spot"):
            return front_m >= m.s_m - 0.5
        return s_rear_m >= m.s_m
