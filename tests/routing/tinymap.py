"""A small RNDF in local x/y metres with known geometry, for routing tests.

Segment 1: two eastbound lanes (1.1 left at y = 3.5, 1.2 right at y = 0), x = 0..200 every 20 m.
Segment 2: a two-way dead end: 2.1 eastbound at y = 0 and 2.2 westbound at y = 4, x = 230..430;
  the RNDF's exit 2.1.11 -> 2.2.1 is a U-turn.
Segment 3: the way back, 3.1 from (215, 30) over (100, 60) to (-20, 30), exits to 1.1.1/1.2.1.
Zone 4: a square perimeter around (100, 120) entered from 3.1.2, left back to 3.1.3, one spot.
"""

from __future__ import annotations

import rndf


def _lane(lane: str, pts: list[tuple[float, float]], extra: str = "") -> str:
    lines = [f"lane\t{lane}", f"num_waypoints\t{len(pts)}", "lane_width\t12"]
    if extra:
        lines.append(extra.strip())
    lines += [f"{lane}.{k}\t{x:.3f}\t{y:.3f}" for k, (x, y) in enumerate(pts, 1)]
    lines.append("end_lane")
    return "\n".join(lines)


def tiny_text() -> str:
    l11 = [(20.0 * k, 3.5) for k in range(11)]
    l12 = [(20.0 * k, 0.0) for k in range(11)]
    l21 = [(230.0 + 20.0 * k, 0.0) for k in range(11)]
    l22 = [(430.0 - 20.0 * k, 4.0) for k in range(11)]
    l31 = [(215.0, 30.0), (100.0, 60.0), (-20.0, 30.0)]
    return "\n".join([
        "RNDF_name\ttiny",
        "num_segments\t3",
        "num_zones\t1",
        "format_version\t1.0",
        "segment\t1", "num_lanes\t2", "segment_name\tTwo_Lanes",
        _lane("1.1", l11, "exit\t1.1.11\t2.1.1"),
        _lane("1.2", l12, "checkpoint\t1.2.5\t1\nexit\t1.2.11\t2.1.1"),
        "end_segment",
        "segment\t2", "num_lanes\t2", "segment_name\tDead_End",
        _lane("2.1", l21, "exit\t2.1.11\t2.2.1"),
        _lane("2.2", l22, "checkpoint\t2.2.6\t2\nexit\t2.2.11\t3.1.1"),
        "end_segment",
        "segment\t3", "num_lanes\t1", "segment_name\tBack",
        _lane("3.1", l31, "checkpoint\t3.1.3\t4\nexit\t3.1.2\t4.0.1\nexit\t3.1.3\t1.1.1\n"
              "exit\t3.1.3\t1.2.1"),
        "end_segment",
        "zone\t4", "num_spots\t1", "zone_name\tLot",
        "perimeter\t4.0", "num_perimeterpoints\t4", "exit\t4.0.3\t3.1.3",
        "4.0.1\t80.000\t100.000", "4.0.2\t120.000\t100.000", "4.0.3\t120.000\t140.000",
        "4.0.4\t80.000\t140.000",
        "end_perimeter",
        "spot\t4.1", "spot_width\t12", "checkpoint\t4.1.2\t3",
        "4.1.1\t100.000\t110.000", "4.1.2\t100.000\t116.000",
        "end_spot",
        "end_zone",
        "end_file",
        "",
    ])


def tiny() -> rndf.RoadNetwork:
    net = rndf.parse_rndf(tiny_text(), filename="tiny.rndf")
    assert isinstance(net, rndf.RoadNetwork)
    return net


def tiny_mdf_text(checkpoints: list[int]) -> str:
    return "\n".join([
        "MDF_name\ttiny_mission", "RNDF\ttiny", "format_version\t1.0",
        "checkpoints", f"num_checkpoints\t{len(checkpoints)}", *[str(c) for c in checkpoints],
        "end_checkpoints",
        "speed_limits", "num_speed_limits\t2", "1\t0\t20", "2\t0\t10", "end_speed_limits",
        "end_file", "",
    ])
