"""Loading maps of the shared corpus (skipping cleanly without it). Same location rule as
``tests/conftest.py``: ``$SSTI_SHARED_DATA`` or ``../shared/data/rndf`` beside the checkout."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import rndf

SHARED_RNDF = Path(os.environ.get("SSTI_SHARED_DATA")
                   or Path(__file__).resolve().parents[3] / "shared" / "data" / "rndf")


def shared_map(name: str) -> rndf.RoadNetwork:
    path = SHARED_RNDF / name
    if not path.is_file():
        pytest.skip(f"{name} is not in the shared RNDF corpus at {SHARED_RNDF} "
                    "(clone the project beside ../shared or set SSTI_SHARED_DATA)")
    net = rndf.load(path)
    assert isinstance(net, rndf.RoadNetwork)
    return net
