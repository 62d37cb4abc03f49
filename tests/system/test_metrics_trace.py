"""The strict metrics per sample in trace.csv (issue 16.1): the columns are there, and the run's
figures in run.json's "metrics" are the per-sample columns' max / min / time sums."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ssti_plan.config import load_config
from ssti_plan.sim import metrics as M
from ssti_plan.sim.record import write_outputs
from ssti_plan.sim.scenario import EndConditions, load_scenario
from ssti_plan.sim.simulator import Simulation

SCENARIOS = Path(__file__).resolve().parents[2] / "ssti_plan" / "scenarios"
RECORDED = ["t", "x", "y", "yaw", "v", "steer", "accel", "gear", "behavior", "lat_err"]


@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, dict[str, np.ndarray]]:
    """follow_lead for 15 s (the lead car ahead: clearance is defined) written out."""
    sc, base = load_scenario(SCENARIOS / "follow_lead.yaml")
    sc = sc.model_copy(update={"end": EndConditions(time_limit_s=15.0), "expect": None})
    cfg = load_config(None, dict(sc.config) or None).config
    res = Simulation(sc, cfg, base).run()
    out = tmp_path_factory.mktemp("trace")
    paths = write_outputs(res, out)
    doc = json.loads(paths["run.json"].read_text())
    with paths["trace.csv"].open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    cols = {k: np.array([float(r[k]) if r[k] != "" else math.nan for r in rows])
            for k in rows[0] if k not in ("gear", "behavior")}
    return doc, cols


def test_trace_csv_has_the_metric_columns(outputs) -> None:
    doc, cols = outputs
    assert list(cols) == [k for k in RECORDED if k not in ("gear", "behavior")] + \
        list(M.SAMPLE_COLUMNS)
    n = len(cols["t"])
    assert n > 500 and all(len(c) == n for c in cols.values())
    for flag in M.FLAG_COLUMNS:
        assert set(np.unique(cols[flag])) <= {0.0, 1.0}
    assert np.isfinite(cols["clearance"]).mean() > 0.9  # the lead is always there


def _close(a: float, b: float | None, tol: float) -> bool:
    return b is not None and abs(a - b) <= tol


def test_the_columns_agree_with_run_json(outputs) -> None:
    doc, c = outputs
    m = doc["metrics"]
    r_min = doc["vehicle"]["min_turn_radius_m"]
    dt = np.diff(c["t"], prepend=0.0)
    assert _close(float(np.nanmin(c["clearance"])), m["clearance"]["min_clearance_m"], 1e-3)
    assert _close(float(np.nanmax(np.abs(c["long_jerk"]))),
                  m["comfort"]["max_long_jerk_mps3"], 1e-3)
    assert _close(float(np.nanmax(np.abs(c["lat_accel"]))),
                  m["comfort"]["max_lat_accel_mps2"], 1e-3)
    assert _close(float(np.nanmax(np.abs(c["curvature"]))) * r_min,
                  m["curvature"]["max_ratio"], 1e-3)
    assert _close(float(c["offroad_area"].max()), m["road"]["max_outside_area_m2"], 1e-3)
    assert _close(float(dt[c["opposing_lane"] > 0].sum()), m["road"]["opposing_lane_s"], 1e-3)
    assert _close(float(dt[c["no_lane"] > 0].sum()), m["road"]["no_lane_s"], 1e-3)
    assert _close(float(np.abs(c["lat_err"]).max()), m["tracking"]["max_lateral_error_m"], 1e-3)
    assert m["clearance"]["min_clearance_m"] > 1.0  # following at a gap: a real value


def test_the_columns_show_a_violation() -> None:
    """Four seconds centred in lane 3.1, then four seconds 1 m past its kerb beside a box:
    the area, no-lane-free and below-margin columns flag exactly the second half."""
    import rndf
    from ssti_plan.config import adapters
    from ssti_plan.drive_plan import DrivePlanner
    from tests.system.test_metrics import DIMS, LIM, _along, _lane_stretch

    cfg = load_config().config
    net = rndf.load_builtin("darpa_sample")
    paths = DrivePlanner(net, None, adapters.vehicle_params(cfg), default_lane_width_m=3.66)
    road = M.strict_road(net, paths, 3.66)
    x, y, yaw = _lane_stretch(paths, "3.1")
    half = 0.5 * 3.6576
    tr = np.vstack([_along(x, y, yaw, 0.0, seconds=4.0),
                    _along(x, y, yaw, -(half - 0.5 * DIMS.width_m + 1.0), seconds=4.0)])
    tr[:, 0] = np.arange(1, len(tr) + 1) / 50.0
    n = len(tr) // 2
    # a box 0.1 m right of the footprint at the end (the margin is 0.3 m)
    rx, ry = math.sin(yaw), -math.cos(yaw)
    cx, cy = tr[-1, 1] + (1.0 + 0.5 * DIMS.length_m) * math.cos(yaw), \
        tr[-1, 2] + (1.0 + 0.5 * DIMS.length_m) * math.sin(yaw)
    d = 0.5 * DIMS.width_m + 0.1 + 0.5
    box = [(float(t), "box", cx + d * rx, cy + d * ry, yaw, 2.0, 1.0) for t in tr[::5, 0]]
    m = M.compute_metrics(tr, box, ["drive"], road, DIMS, LIM)
    c = m.samples
    assert set(c) == set(M.SAMPLE_COLUMNS) and all(len(v) == len(tr) for v in c.values())
    assert c["offroad_area"].max() == pytest.approx(m.road.max_outside_area_m2)
    assert m.road.max_outside_area_m2 == pytest.approx(1.0 * DIMS.length_m, rel=0.02)
    assert not c["offroad_area"][:n].any() and (c["offroad_area"][n + 1:] > 4.0).all()
    assert not c["opposing_lane"].any()
    assert c["below_margin"][-1] and not c["below_margin"][:n].any()
    assert np.nanmin(c["clearance"]) == pytest.approx(m.clearance.min_clearance_m, abs=1e-9)
    assert m.clearance.min_clearance_m == pytest.approx(0.1, abs=1e-6)
