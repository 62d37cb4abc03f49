"""Fixtures of the rndf tests: small, strictly valid RNDF/MDF texts (line numbers matter: the
malformed-input tests edit given lines) and the parsed shared corpus."""

from __future__ import annotations

from pathlib import Path

import pytest

import rndf

RNDF = """\
RNDF_name\ttiny
num_segments\t2
num_zones\t1
format_version\t1.0
creation_date\t2007-01-01
segment\t1
num_lanes\t2
segment_name\tMain_St
lane\t1.1
num_waypoints\t3
lane_width\t12
left_boundary\tdouble_yellow
right_boundary\tsolid_white
checkpoint\t1.1.3\t1
stop\t1.1.3
exit\t1.1.3\t2.1.1
1.1.1\t38.000000\t-77.000000
1.1.2\t38.000000\t-76.999000
1.1.3\t38.000000\t-76.998000
end_lane
lane\t1.2
num_waypoints\t2
lane_width\t12
left_boundary\tdouble_yellow
1.2.1\t38.000040\t-76.998000
1.2.2\t38.000040\t-77.000000
end_lane
end_segment
segment\t2
num_lanes\t1
lane\t2.1
num_waypoints\t2
lane_width\t14
exit\t2.1.2\t3.0.1
2.1.1\t38.000100\t-76.998000
2.1.2\t38.001000\t-76.998000
end_lane
end_segment
zone\t3
num_spots\t1
zone_name\tLot
perimeter\t3.0
num_perimeterpoints\t4
exit\t3.0.2\t1.1.1
3.0.1\t38.001100\t-76.998100
3.0.2\t38.001100\t-76.997000
3.0.3\t38.001900\t-76.997000
3.0.4\t38.001900\t-76.998100
end_perimeter
spot\t3.1
spot_width\t10
checkpoint\t3.1.2\t2
3.1.1\t38.001500\t-76.997800
3.1.2\t38.001500\t-76.997700
end_spot
end_zone
end_file
"""

MDF = """\
MDF_name\ttiny_mission
RNDF\ttiny
format_version\t1.0
creation_date\t2007-01-01
checkpoints
num_checkpoints\t3
1
2
1
end_checkpoints
speed_limits
num_speed_limits\t3
1\t5\t25
2\t0\t20
3\t5\t10
end_speed_limits
end_file
"""




@pytest.fixture
def tiny_rndf_text() -> str:
    return RNDF


@pytest.fixture
def tiny_mdf_text() -> str:
    return MDF


@pytest.fixture(scope="session")
def tiny_net() -> rndf.RoadNetwork:
    return rndf.parse_rndf(RNDF, filename="tiny.rndf", strict=True)


@pytest.fixture(scope="session")
def sample_net() -> rndf.RoadNetwork:
    return rndf.load_builtin("darpa_sample")


@pytest.fixture(scope="session")
def inventory(shared_rndf_dir: Path) -> dict[str, dict[str, str]]:
    """The INVENTORY.md tables of the shared corpus: file name -> column -> cell text."""
    out: dict[str, dict[str, str]] = {}
    header: list[str] = []
    for line in (shared_rndf_dir / "INVENTORY.md").read_text(encoding="utf-8").splitlines():
        if not line.startswith("|"):
            header = []
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] == "file":
            header = cells
        elif header and not set(cells[0]) <= {"-"}:
            out[cells[0]] = dict(zip(header, cells, strict=True))
    return out
