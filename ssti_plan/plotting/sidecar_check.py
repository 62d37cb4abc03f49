"""What a run figure must show: its sidecar JSON checked against the run's run.json (every
event, inset and turnaround drawn)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ssti_plan.plotting.run_content import excluded_points, obstacle_tracks, place_events

if TYPE_CHECKING:
    from ssti_plan.sim.simulator import RunResult


# ---- what a figure must show ----------------------------------------------------------------
TURNAROUND_KINDS = frozenset({"k_turn", "u_turn", "back_up"})


def sidecar_problems(result: RunResult, run_doc: dict[str, Any],
                     traces_doc: dict[str, Any] | None = None) -> list[str]:
    """What run.png (``run_doc``: its sidecar) or traces.png (``traces_doc``) fails to show of
    ``result``: a timeline event not listed, a CIM event outside every inset or without its
    inset, a turnaround inset without footprints, an obstacle or excluded point not drawn, a
    CIM event without its line in traces.png. Empty: all shown."""
    out = []
    listed = {(round(e["t_s"], 3), e["kind"]): e for e in run_doc.get("events", [])}
    insets = {i["label"]: i for i in run_doc.get("insets", [])}
    for e in place_events(result):
        doc = listed.get((round(e.t_s, 3), e.kind))
        if doc is None:
            out.append(f"event {e.kind} at {e.t_s:.1f} s not in run.png")
            continue
        if not e.cim:
            continue
        ins = insets.get(doc.get("inset") or "")
        if ins is None:
            out.append(f"CIM event {e.kind} at {e.t_s:.1f} s has no inset")
            continue
        x0, x1, y0, y1 = ins["extent_m"]
        if not (x0 <= e.x_m <= x1 and y0 <= e.y_m <= y1) or doc["index"] not in \
                ins.get("events_shown", []):
            out.append(f"CIM event {e.kind} at {e.t_s:.1f} s not shown in inset {ins['label']}")
        if e.kind in TURNAROUND_KINDS and not ins.get("footprints"):
            out.append(f"inset {ins['label']} of {e.kind} has no footprints")
    drawn = {o["id"] for o in run_doc.get("obstacles", [])}
    for ob in obstacle_tracks(result):
        if ob.id not in drawn:
            out.append(f"obstacle {ob.id} not in run.png")
    shown = {p["id"] for p in run_doc.get("excluded", [])}
    for wid, _, _ in excluded_points(result):
        if wid not in shown:
            out.append(f"excluded point {wid} not in run.png")
    if traces_doc is not None:
        lines = {(round(x["t_s"], 3), x["kind"]) for x in traces_doc.get("event_lines", [])}
        for e in place_events(result):
            if e.cim and (round(e.t_s, 3), e.kind) not in lines:
                out.append(f"CIM event {e.kind} at {e.t_s:.1f} s has no line in traces.png")
    return out
