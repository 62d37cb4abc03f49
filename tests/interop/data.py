"""The data and optional packages of the interop tests: the Lanelet2 and CommonRoad data beside the RNDF corpus
(``../shared/data/lanelet2``, ``../shared/data/commonroad``: siblings of ``SSTI_SHARED_DATA``)
and the optional packages of the ``interop`` extra. Without the data a test skips naming the
folder; without a package it skips naming the extra."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from tests.conftest import shared_rndf_path

DATA = shared_rndf_path().parent
LANELET2_DIR = DATA / "lanelet2"
COMMONROAD_DIR = DATA / "commonroad"
EXTRA_REASON = ('needs the optional package {pkg!r} of the "interop" extra '
                '(pip install -e ".[interop]")')


def _have(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


HAVE_LANELET2 = _have("lanelet2")
HAVE_COMMONROAD = _have("commonroad") and _have("commonroad.common.file_reader")
HAVE_DRIVABILITY = _have("commonroad_dc")

requires_lanelet2 = pytest.mark.skipif(not HAVE_LANELET2,
                                       reason=EXTRA_REASON.format(pkg="lanelet2"))
requires_commonroad = pytest.mark.skipif(not HAVE_COMMONROAD,
                                         reason=EXTRA_REASON.format(pkg="commonroad-io"))
requires_drivability = pytest.mark.skipif(
    not HAVE_DRIVABILITY, reason=EXTRA_REASON.format(pkg="commonroad-drivability-checker"))


def _files(folder: Path, pattern: str) -> list[Path]:
    return sorted(folder.glob(pattern)) if folder.is_dir() else []


LANELET2_MAPS = _files(LANELET2_DIR, "*.osm")
COMMONROAD_FILES = _files(COMMONROAD_DIR, "*.xml")
