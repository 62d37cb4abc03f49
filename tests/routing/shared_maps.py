"""Loading maps of the shared corpus (skipping cleanly without it)."""

from __future__ import annotations

import pytest

import rndf
from tests.conftest import HAVE_SHARED, SHARED_RNDF, SKIP_REASON  # type: ignore[import-not-found]


def shared_map(name: str) -> rndf.RoadNetwork:
    if not HAVE_SHARED or not (SHARED_RNDF / name).is_file():
        pytest.skip(SKIP_REASON if not HAVE_SHARED else f"{name} not in the shared corpus")
    net = rndf.load(SHARED_RNDF / name)
    assert isinstance(net, rndf.RoadNetwork)
    return net
