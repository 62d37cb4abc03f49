"""Recorded traffic (``kind: recorded``): the schema and the replay, against hand answers."""

from __future__ import annotations

import math

import pytest

from ssti_plan.config.loader import ConfigError
from ssti_plan.sim.scenario import Recorded, RecordedPoint, parse_scenario
from ssti_plan.sim.traffic import RecordedTrack

DOC = """
name: replay
map: darpa_sample
mission: darpa_sample_mdf
traffic:
  - kind: recorded
    id: car
    points:
      - {t_s: 0.0, x_m: 0.0, y_m: 0.0, yaw_rad: 3.0, v_mps: 10.0}
      - {t_s: 2.0, x_m: 20.0, y_m: 0.0, yaw_rad: -3.0, v_mps: 10.0}
"""


def test_recorded_entry_parses() -> None:
    sc = parse_scenario(DOC)
    (entry,) = sc.traffic
    assert isinstance(entry, Recorded) and entry.at_end == "leave"
    assert [p.t_s for p in entry.points] == [0.0, 2.0]


def test_times_must_increase() -> None:
    bad = DOC.replace("t_s: 2.0", "t_s: 0.0")
    with pytest.raises(ConfigError, match="increasing t_s"):
        parse_scenario(bad)


def test_replay_interpolates_and_leaves() -> None:
    track = RecordedTrack.of(parse_scenario(DOC).traffic[0])
    box = track.box(1.0)
    assert box is not None
    assert (box.x_m, box.y_m) == pytest.approx((10.0, 0.0))   # halfway in time
    # 3.0 -> -3.0 rad turns the short way through pi, not back through 0
    assert math.cos(box.yaw_rad - math.pi) == pytest.approx(1.0, abs=1e-6)
    assert track.box(-1.0).x_m == pytest.approx(0.0)         # before the first point
    assert track.box(2.5) is None                             # gone after the last


def test_replay_stays_when_told_to() -> None:
    entry = Recorded(id="c", points=(RecordedPoint(t_s=0.0, x_m=1.0, y_m=2.0, yaw_rad=0.0),),
                     at_end="stop")
    box = RecordedTrack.of(entry).box(100.0)
    assert box is not None and (box.x_m, box.y_m, box.vx_mps) == pytest.approx((1.0, 2.0, 0.0))
