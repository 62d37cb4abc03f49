"""Fixtures of the interop tests (see data.py for the data folders and the skips)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.interop.data import COMMONROAD_DIR, COMMONROAD_FILES, LANELET2_DIR, LANELET2_MAPS


def _need(folder: Path, files: list[Path]) -> None:
    if not files:
        pytest.skip(f"the shared data is not at {folder} (clone the project beside ../shared "
                    "or set SSTI_SHARED_DATA to its rndf folder)")


@pytest.fixture(scope="session")
def mapping_example() -> Path:
    _need(LANELET2_DIR, LANELET2_MAPS)
    path = LANELET2_DIR / "mapping_example.osm"
    if not path.is_file():
        pytest.skip(f"{path} is missing")
    return path


@pytest.fixture(scope="session")
def commonroad_files() -> list[Path]:
    _need(COMMONROAD_DIR, COMMONROAD_FILES)
    return COMMONROAD_FILES
