"""rndf.load / read_text read only regular files of bounded size (issue 14.5), and a file
repeating one deviation does not make the parser hold a warning per line (issue 14.4)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import rndf
from rndf.parser import MAX_WARNINGS_PER_CODE, read_text


@pytest.mark.parametrize("make", ["dev_zero", "fifo", "directory", "missing"])
def test_only_regular_files_are_read(tmp_path: Path, make: str) -> None:
    if make == "dev_zero":
        path = Path("/dev/zero")
    elif make == "fifo":
        path = tmp_path / "pipe.rndf"
        os.mkfifo(path)  # no writer: a blocking open would wait forever
    elif make == "directory":
        path = tmp_path
    else:
        path = tmp_path / "absent.rndf"
    with pytest.raises(rndf.ParseError) as e:
        rndf.load(path)
    assert e.value.code == "io_error" and str(e.value).startswith(f"{path}:0:")


def test_a_file_over_the_limit_is_refused_without_reading_it(tmp_path: Path) -> None:
    big = tmp_path / "sparse.rndf"
    with open(big, "wb") as fh:
        fh.truncate(100 * 1024**3)  # 100 GiB, sparse: reading it would take minutes
    with pytest.raises(rndf.ParseError, match="at most"):
        rndf.load(big)
    small = tmp_path / "small.rndf"
    small.write_text("RNDF_name\tx\n" * 20)
    with pytest.raises(rndf.ParseError, match="at most 100 are read"):
        read_text(small, max_bytes=100)


def test_repeated_deviations_are_listed_up_to_a_cap() -> None:
    lines = ["RNDF_name\tx", "num_segments\t1", "num_zones\t0", "segment\t1", "num_lanes\t1",
             "lane\t1.1", "num_waypoints\t2", "lane_width\t12"]
    lines += [f"made_up_keyword\t{i}" for i in range(MAX_WARNINGS_PER_CODE + 500)]
    lines += ["1.1.1\t38.0\t-77.0", "1.1.2\t38.001\t-77.0", "end_lane", "end_segment",
              "end_file"]
    net = rndf.parse_rndf("\n".join(lines) + "\n")
    unknown = [w for w in net.warnings if w.code == "unknown_keyword"]
    assert len(unknown) == MAX_WARNINGS_PER_CODE + 1
    assert "not listed" in unknown[-1].message
    # every extension is still kept: only the warnings are capped
    assert len(net.segments[0].lanes[0].extensions) == MAX_WARNINGS_PER_CODE + 500
