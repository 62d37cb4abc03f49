"""``traces.png``: speed with the plan's speed cap, acceleration, steering with its limit,
lateral error, the lead gap and time to collision (from the obstacle log), and a gear /
behaviour band, with a line at every CIM event; a sidecar JSON beside it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ssti_plan.plotting import style as S
from ssti_plan.plotting.run_content import place_events

if TYPE_CHECKING:
    from ssti_plan.sim.simulator import RunResult


# ---- traces.png -------------------------------------------------------------------------------
def _runs_of(values: np.ndarray) -> list[tuple[int, int]]:
    """[start, end) index ranges of equal consecutive values."""
    if len(values) == 0:
        return []
    cut = np.flatnonzero(values[1:] != values[:-1]) + 1
    return list(zip(np.r_[0, cut].tolist(), np.r_[cut, len(values)].tolist(), strict=True))


def speed_cap_mps(result: RunResult) -> np.ndarray:
    """The last plan's speed cap at each trace sample (its nearest planned point within 3 m;
    NaN where the car drove off that plan, e.g. before a reroute)."""
    from scipy.spatial import cKDTree

    tr = result.trace
    runs = result.plan.runs
    if len(tr) == 0 or not runs:
        return np.full(len(tr), np.nan)
    xy = np.vstack([np.column_stack([r.path.x_m, r.path.y_m]) for r in runs])
    cap = np.concatenate([np.asarray(r.v_cap_mps, float) for r in runs])
    d, i = cKDTree(xy).query(tr[:, 1:3], distance_upper_bound=3.0)
    out = np.full(len(tr), np.nan)
    ok = np.isfinite(d)
    out[ok] = cap[i[ok]]
    return out


def lead_gap(result: RunResult) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From the obstacle log (ground truth, every deliberative tick): (t, gap, ttc) of the
    nearest box ahead in the car's corridor (its half width plus the box's half extent across
    the heading plus 0.3 m: a car in the next lane is not a lead): gap from the front bumper
    to the box's near side along the heading [m], time to collision at the closing speed of
    the last tick [s] (inf when not closing)."""
    tr = result.trace
    if not result.obstacles or len(tr) == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    ids = [o[1] for o in result.obstacles]
    a = np.array([(o[0], o[2], o[3], o[4], o[5], o[6]) for o in result.obstacles])
    t, x, y, oyaw, length, width = a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5]
    vx, vy = np.zeros(len(a)), np.zeros(len(a))
    uid = np.array(ids)
    for oid in set(ids):
        k = np.flatnonzero(uid == oid)
        if len(k) >= 2:
            dt = np.maximum(np.diff(t[k]), 1e-6)
            vx[k[1:]] = np.diff(x[k]) / dt
            vy[k[1:]] = np.diff(y[k]) / dt
    i = np.clip(np.searchsorted(tr[:, 0], t), 0, len(tr) - 1)
    ex, ey, eyaw, ev = tr[i, 1], tr[i, 2], tr[i, 3], tr[i, 4]
    c, s = np.cos(eyaw), np.sin(eyaw)
    dx = (x - ex) * c + (y - ey) * s
    dy = -(x - ex) * s + (y - ey) * c
    v = result.vehicle
    front = v["length_m"] - v["rear_overhang_m"]
    # the box's half extents along and across the car's heading
    rel = oyaw - eyaw
    half_along = np.abs(length / 2 * np.cos(rel)) + np.abs(width / 2 * np.sin(rel))
    half_across = np.abs(length / 2 * np.sin(rel)) + np.abs(width / 2 * np.cos(rel))
    ahead = (dx > 0) & (np.abs(dy) <= v["width_m"] / 2 + half_across + 0.3)
    gap = np.where(ahead, dx - front - half_along, np.inf)
    closing = ev - (vx * c + vy * s)
    ttc = np.where(ahead & (closing > 0.1) & (gap > 0), np.maximum(gap, 0) / np.maximum(
        closing, 0.1), np.inf)
    times, start = np.unique(t, return_index=True)
    g = np.minimum.reduceat(gap, start)
    q = np.minimum.reduceat(ttc, start)
    return times, g, q


def plot_traces(result: RunResult, out: Path, title: str | None = None) -> Path:
    """traces.png and traces.png.json (see the module doc)."""
    with matplotlib.rc_context(S.RC):
        return _plot_traces(result, Path(out), title)


def _plot_traces(result: RunResult, out: Path, title: str | None) -> Path:
    tr = result.trace
    lt, gap, ttc = lead_gap(result)
    has_lead = bool(np.isfinite(gap).any())
    names = ["speed", "accel", "steer", "lateral_error"] + (["lead"] if has_lead else []) + \
        ["band"]
    ratios = [1.3, 0.9, 1.0, 0.8] + ([1.0] if has_lead else []) + [0.45]
    fig = Figure(figsize=(12, 1.9 * sum(ratios) + 1.0))
    axes = fig.subplots(len(names), 1, sharex=True, gridspec_kw={"height_ratios": ratios})
    ax = dict(zip(names, axes, strict=True))
    v = result.vehicle
    steer_lim_deg = math.degrees(math.atan(v["wheelbase_m"] / v["min_turn_radius_m"]))
    panels: dict[str, list[str]] = {}
    if len(tr):
        t = tr[:, 0]
        cap = speed_cap_mps(result)
        ax["speed"].plot(t, tr[:, 4], lw=0.9, label="speed")
        ax["speed"].plot(t, cap, lw=0.9, color="tab:red", ls="--",
                         label="speed cap of the last plan")
        ax["speed"].set_ylabel("speed [m/s]")
        ax["speed"].legend(loc="upper right", ncol=2)
        panels["speed"] = ["speed", "speed cap of the last plan"]
        ax["accel"].plot(t, tr[:, 6], lw=0.8, color="tab:orange")
        ax["accel"].set_ylabel("accel [m/s²]")
        panels["accel"] = ["accel"]
        ax["steer"].plot(t, np.degrees(tr[:, 5]), lw=0.8, color="tab:green", label="steering")
        for sgn in (1, -1):
            ax["steer"].axhline(sgn * steer_lim_deg, color="k", ls=":", lw=0.8,
                                label="limit for R_min" if sgn > 0 else None)
        ax["steer"].set_ylabel("steer [deg]")
        ax["steer"].legend(loc="upper right", ncol=2)
        panels["steer"] = ["steering", f"limit ±{steer_lim_deg:.1f} deg (atan(L / R_min))"]
        if tr.shape[1] > 9:
            ax["lateral_error"].plot(t, tr[:, 9], lw=0.8, color="tab:red")
        ax["lateral_error"].set_ylabel("lat err [m]")
        panels["lateral_error"] = ["lateral error to the path"]
    if has_lead:
        a = ax["lead"]
        a.plot(lt, np.where(np.isfinite(gap), gap, np.nan), color="tab:blue", lw=0.9,
               label="lead gap [m]")
        a.set_ylabel("lead gap [m]")
        b = a.twinx()
        b.plot(lt, np.where(np.isfinite(ttc), np.minimum(ttc, 30.0), np.nan), color="tab:red",
               lw=0.9, label="time to collision [s]")
        b.set_ylabel("TTC [s] (≤ 30)")
        b.set_ylim(0, 31)
        a.legend(handles=[*a.get_lines(), *b.get_lines()], loc="upper right", ncol=2)
        panels["lead"] = ["lead gap (obstacle log, nearest box ahead)", "time to collision"]
    band = ax["band"]
    bands: dict[str, list[dict[str, Any]]] = {"gear": [], "behavior": []}
    if len(tr):
        t = tr[:, 0]
        tend = np.r_[t[1:], t[-1]]
        for a0, a1 in _runs_of(tr[:, 7].astype(int)):
            g = S.GEAR_OF_SIGN.get(int(tr[a0, 7]), "drive")
            band.broken_barh([(t[a0], tend[a1 - 1] - t[a0])], (1.05, 0.9),
                             color=S.GEAR_COLOURS[g])
            bands["gear"].append({"gear": g, "t_start_s": round(float(t[a0]), 3),
                                  "t_end_s": round(float(tend[a1 - 1]), 3)})
        for a0, a1 in _runs_of(tr[:, 8].astype(int)):
            name = result.behaviors[int(tr[a0, 8])]
            band.broken_barh([(t[a0], tend[a1 - 1] - t[a0])], (0.05, 0.9),
                             color=S.BEHAVIOR_COLOURS.get(name, "0.8"))
            bands["behavior"].append({"behavior": name, "t_start_s": round(float(t[a0]), 3),
                                      "t_end_s": round(float(tend[a1 - 1]), 3)})
    band.set_ylim(0, 2)
    band.set_yticks([0.5, 1.5], ["behaviour", "gear"])
    used = list(dict.fromkeys(b["behavior"] for b in bands["behavior"]))
    gears = list(dict.fromkeys(b["gear"] for b in bands["gear"]))
    band.legend(handles=[Patch(color=S.GEAR_COLOURS[g], label=f"gear {g}") for g in gears] +
                [Patch(color=S.BEHAVIOR_COLOURS.get(n, "0.8"), label=n) for n in used],
                loc="upper center", bbox_to_anchor=(0.5, -0.55), ncol=min(10, len(gears) +
                                                                        len(used)),
                frameon=False)
    lines = [e for e in place_events(result) if e.cim]
    for e in lines:
        st = S.event_style(e.kind)
        for a in axes:
            a.axvline(e.t_s, color=st.colour, lw=0.8, alpha=0.8, ls="-", zorder=0)
    top = axes[0]
    for k, e in enumerate(lines):
        top.annotate(f"{e.kind}", (e.t_s, 1.0), xycoords=("data", "axes fraction"),
                     rotation=90, fontsize=6.5, va="bottom", ha="center",
                     color=S.event_style(e.kind).colour, xytext=(0, 2 + 28 * (k % 2)),
                     textcoords="offset points", annotation_clip=False)
    for a in axes[:-1]:
        a.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    j = result.to_json()
    head = title or result.network.name
    fig.suptitle(f"{head}: {j['outcome']} at {j['sim_time_s']:.0f} s; CIM events marked",
                 y=0.995)
    fig.subplots_adjust(left=0.07, right=0.93, top=0.9, bottom=0.09, hspace=0.12)
    sidecar = {"kind": "traces", "title": fig._suptitle.get_text(), "panels": panels,
               "steer_limit_deg": round(steer_lim_deg, 3),
               "event_lines": [{"index": e.index, "t_s": round(e.t_s, 3), "kind": e.kind}
                               for e in lines],
               "bands": bands, "lead": {"shown": has_lead, "min_gap_m": S.rounded(
                   float(np.min(gap)) if len(gap) else math.inf),
                   "min_ttc_s": S.rounded(float(np.min(ttc)) if len(ttc) else math.inf)}}
    return S.save(fig, out, sidecar, dpi=100, tight=False)
