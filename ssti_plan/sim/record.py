"""Writing a run's outputs: run.json, trace.csv, obstacles.csv, map.geojson, run.png,
traces.png (and run.gif on request). All positions are in the map's local metric frame;
the trace is the rear axle."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ssti_plan.sim.metrics import FLAG_COLUMNS, SAMPLE_COLUMNS, RunMetrics
from ssti_plan.sim.result import RunResult

GEAR_NAMES = {1.0: "drive", -1.0: "reverse", 0.0: "park"}


def write_outputs(result: RunResult, out_dir: Path, gif: bool = False,
                  title: str | None = None) -> dict[str, Path]:
    """Write every output file into ``out_dir`` (created); returns {name: path}. The figures
    (titled ``title``, default the map's name) each get a sidecar JSON of what they show
    (``run.png.json``, ``traces.png.json``, ``run.gif.json``; docs/plotting.md)."""
    import rndf.geojson

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {name: out_dir / name for name in
             ("run.json", "trace.csv", "obstacles.csv", "map.geojson", "run.png", "traces.png")}
    paths["run.json"].write_text(json.dumps(result.to_json(), indent=2) + "\n", "utf-8")
    write_trace_csv(result, paths["trace.csv"])
    with paths["obstacles.csv"].open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "id", "x", "y", "yaw", "length", "width"])
        for t, oid, x, y, yaw, length, width in result.obstacles:
            w.writerow([f"{t:.3f}", oid, f"{x:.4f}", f"{y:.4f}", f"{yaw:.5f}", f"{length:.3f}",
                        f"{width:.3f}"])
    doc = rndf.geojson.to_geojson(result.network, frame="local")
    paths["map.geojson"].write_text(json.dumps(doc) + "\n", "utf-8")
    from ssti_plan.plotting.run import plot_run
    from ssti_plan.plotting.style import sidecar_path
    from ssti_plan.plotting.traces import plot_traces

    plot_run(result, paths["run.png"], title)
    plot_traces(result, paths["traces.png"], title)
    if gif:
        from ssti_plan.plotting.run_gif import animate_run

        paths["run.gif"] = out_dir / "run.gif"
        animate_run(result, paths["run.gif"])
    for name in [n for n in paths if n.endswith((".png", ".gif"))]:
        paths[f"{name}.json"] = sidecar_path(paths[name])
    return paths


def write_trace_csv(result: RunResult, path: Path) -> None:
    """trace.csv: the recorded columns, the lateral error to the planned path, then the strict
    metrics' per-sample columns (metrics.SAMPLE_COLUMNS; empty cells where undefined, the
    flags 0/1) when the run's metrics were computed."""
    tr = result.trace
    samples = result.metrics.samples if result.metrics is not None else {}
    extra = [k for k in SAMPLE_COLUMNS if len(samples.get(k, ())) == len(tr)]
    lat = tr[:, 9] if tr.ndim == 2 and tr.shape[1] > 9 else np.full(len(tr), np.nan)
    cols = [np.asarray(samples[k]) for k in extra]
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["t", "x", "y", "yaw", "v", "steer", "accel", "gear", "behavior", "lat_err",
                    *extra])
        for i, row in enumerate(tr):
            w.writerow([f"{row[0]:.3f}", f"{row[1]:.4f}", f"{row[2]:.4f}", f"{row[3]:.5f}",
                        f"{row[4]:.4f}", f"{row[5]:.5f}", f"{row[6]:.4f}",
                        GEAR_NAMES.get(float(row[7]), "drive"), result.behaviors[int(row[8])],
                        _cell(lat[i]),
                        *(int(c[i]) if k in FLAG_COLUMNS else _cell(c[i])
                          for k, c in zip(extra, cols, strict=True))])


def _cell(v: float) -> str:
    """A float cell: 6 significant digits, empty when undefined (NaN, inf)."""
    return f"{v:.6g}" if math.isfinite(v) else ""


def timeline(result: RunResult) -> str:
    """A readable event timeline and summary."""
    lines = []
    for e in result.events:
        if e.kind.endswith("_done"):
            continue
        detail = f"  ({e.detail})" if e.detail else ""
        lines.append(f"{e.t_s:8.1f} s  {e.kind:<14} {e.where}{detail}")
    j = result.to_json()
    lines.append("")
    lines.append(
        f"completed: {j['completed']}   checkpoints: {len(result.checkpoints_reached)}   "
        f"collisions: {j['collisions']}   road violations: {j['road_violations']}   "
        f"safety stops: {j['safety_interventions']}")
    lines.append(
        f"sim {j['sim_time_s']:.1f} s in {j['wall_time_s']:.1f} s wall "
        f"({j['real_time_factor']:.1f}x real time), worst planning tick "
        f"{j['worst_plan_tick_s'] * 1e3:.1f} ms, curvature ratio driven "
        f"{j['max_curvature_ratio']:.2f} / planned {j['planned_curvature_ratio']:.2f}")
    if result.metrics is not None:
        lines.extend(metrics_summary(result.metrics))
    if result.expectations_met is not None:
        lines.append("expectations: " + ("met" if result.expectations_met else
                                         "NOT met: " + "; ".join(result.expectation_failures)))
    return "\n".join(lines)


def metrics_summary(m: RunMetrics) -> list[str]:
    """The strict metrics' headline numbers (reported, not judged)."""
    c, r, k, tr, f, p = m.curvature, m.road, m.clearance, m.tracking, m.comfort, m.physics
    clear = "none" if math.isinf(k.min_clearance_m) else f"{k.min_clearance_m:.2f} m"
    ttc = "none" if math.isinf(k.min_ttc_s) else f"{k.min_ttc_s:.1f} s"
    return [
        f"strict: curvature ratio {c.max_ratio:.2f} ({c.time_over_s:.1f} s over, steering "
        f"saturated {c.steer_saturated_s:.1f} s); off road {r.time_outside_s:.1f} s in "
        f"{r.outside_episodes} episodes (max {r.max_outside_area_m2:.2f} m2)",
        f"strict: opposing lane {r.opposing_lane_s:.1f} s ({r.opposing_unauthorised_s:.1f} s "
        f"unauthorised), no lane {r.no_lane_s:.1f} s; clearance {clear} (margin "
        f"{k.safety_margin_m:.2f} m: {k.time_below_margin_s:.1f} s below, "
        f"{k.margin_violations} episodes), min TTC {ttc}, cut-in "
        f"{k.max_cut_in_decel_mps2:.1f} m/s2",
        f"strict: lateral error max {tr.max_lateral_error_m:.2f} m rms "
        f"{tr.rms_lateral_error_m:.2f} m; accel long {f.max_long_accel_mps2:.1f} lat "
        f"{f.max_lat_accel_mps2:.1f} m/s2, jerk long {f.max_long_jerk_mps3:.1f} lat "
        f"{f.max_lat_jerk_mps3:.1f} m/s3; gear changes moving {p.gear_changes_moving}, "
        f"accel beyond limits {p.accel_over_limit_samples}, speed beyond limits "
        f"{p.speed_over_limit_samples} samples",
    ]


def trace_columns(result: RunResult) -> dict[str, np.ndarray]:
    tr = result.trace
    return {k: tr[:, i] for i, k in enumerate(("t", "x", "y", "yaw", "v", "steer", "accel"))}
