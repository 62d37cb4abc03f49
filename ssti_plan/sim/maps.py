"""The real maps the scenario generator draws from: the two that ship in the package and the
files of ``../shared/data/rndf`` (``$SSTI_SHARED_DATA``), skipped when absent
(:func:`available_maps`)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

#: generated maps: name -> built-in name or a file of ../shared/data/rndf
MAPS: dict[str, str] = {
    "darpa_sample": "darpa_sample",
    "ucfe": "ucfe",
    "nqe": "shared:darpa_nqe_rndf.rndf",
    "victorville": "shared:cornell_victorville_1.2.rndf",
    "utaustin_prc": "shared:utaustin_prc_large.rndf",
    "stanford_shoreline": "shared:stanford_shoreline.rndf",
}


REPO = Path(__file__).resolve().parents[2]


def shared_dir() -> Path | None:
    """``$SSTI_SHARED_DATA`` or ``../shared/data/rndf`` beside the checkout (None: absent)."""
    env = os.environ.get("SSTI_SHARED_DATA")
    for cand in ([Path(env)] if env else []) + [REPO.parent / "shared" / "data" / "rndf"]:
        if cand.is_dir():
            return cand
    return None


def map_source(spec: str) -> str | None:
    """A scenario ``map`` value for a map spec (a built-in name, or ``shared:FILE``): the name,
    or the shared file's absolute path (None when ../shared is absent)."""
    if not spec.startswith("shared:"):
        return spec
    d = shared_dir()
    return None if d is None else str(d / spec.split(":", 1)[1])


def available_maps(names: Sequence[str] | None = None) -> list[str]:
    """The generator's maps (of ``names``) whose files are present."""
    return [n for n in (list(MAPS) if names is None else names)
            if n in MAPS and map_source(MAPS[n]) is not None]
