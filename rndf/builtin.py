"""Maps shipped with the package (``rndf/data``): DARPA's sample RNDF/MDF and the Urban Challenge
final-event RNDF with its three MDFs. Read with :mod:`importlib.resources`, so they work from an
installed wheel without the shared corpus."""

from __future__ import annotations

from importlib import resources

from rndf.errors import ParseError
from rndf.model import Mission, RoadNetwork
from rndf.parser import parse

BUILTIN_FILES: dict[str, str] = {
    "darpa_sample": "darpa_sample_rndf_rev1.5.rndf",
    "darpa_sample_mdf": "darpa_sample_mdf_rev1.4.mdf",
    "ucfe": "darpa_ucfe_rndf_2007-11-02.rndf",
    "ucfe_mdf_1": "darpa_ucfe_mdf_B26-1.mdf",
    "ucfe_mdf_2": "darpa_ucfe_mdf_B26-2.mdf",
    "ucfe_mdf_3": "darpa_ucfe_mdf_B26-3.mdf",
}
"""Built-in name -> file in ``rndf/data``."""


def builtin_names() -> tuple[str, ...]:
    """The names accepted by :func:`load_builtin`."""
    return tuple(BUILTIN_FILES)


def builtin_text(name: str) -> str:
    """The text of built-in map ``name``; ParseError for an unknown name."""
    try:
        fname = BUILTIN_FILES[name]
    except KeyError:
        raise ParseError(
            f"unknown built-in map {name!r}", file=name, line=0, text=name,
            expected="one of " + ", ".join(BUILTIN_FILES), code="unknown_builtin",
        ) from None
    return resources.files("rndf").joinpath("data", fname).read_text(encoding="utf-8")


def load_builtin(name: str, *, strict: bool = False) -> RoadNetwork | Mission:
    """Parse built-in map ``name`` (see :func:`builtin_names`); its ``source`` is
    ``"builtin:NAME"``."""
    return parse(builtin_text(name), filename=f"builtin:{name}", strict=strict)
