"""Shared fixtures.

Tests that need the public RNDF/MDF corpus in ``../shared/data/rndf`` (beside the checkout)
use the ``shared_rndf_dir`` fixture: on a user's fresh clone without it they skip with a
clear reason; CI (``.ci/run``) refuses to run without it, so CI never skips them.
The location can be overridden with the ``SSTI_SHARED_DATA`` environment variable.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

# every closed-loop run of the suite checks the CIM's changes of mode against the state
# machine's table (ssti_plan.cim.machine); set before anything imports ssti_plan, inherited by
# the CLI subprocesses and forked workers
os.environ.setdefault("SSTI_CIM_STRICT", "1")

REPO = Path(__file__).resolve().parent.parent


def shared_rndf_path() -> Path:
    env = os.environ.get("SSTI_SHARED_DATA")
    if env:
        return Path(env)
    return REPO.parent / "shared" / "data" / "rndf"


SHARED_RNDF = shared_rndf_path()
HAVE_SHARED = SHARED_RNDF.is_dir() and any(SHARED_RNDF.glob("*.rndf"))
SKIP_REASON = (
    f"the public RNDF/MDF corpus is not at {SHARED_RNDF} "
    "(clone the project beside ../shared or set SSTI_SHARED_DATA)"
)


@pytest.fixture(scope="session")
def shared_rndf_dir() -> Path:
    if not HAVE_SHARED:
        pytest.skip(SKIP_REASON)
    return SHARED_RNDF


def shared_files(pattern: str) -> list[Path]:
    """Files of the shared corpus for ``pytest.mark.parametrize`` (empty list if absent)."""
    if not HAVE_SHARED:
        return []
    return sorted(SHARED_RNDF.glob(pattern))


requires_shared = pytest.mark.skipif(not HAVE_SHARED, reason=SKIP_REASON)
