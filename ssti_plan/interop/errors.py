"""The errors of map and scenario import: a bad file names itself, a missing package names
the extra that installs it."""

from __future__ import annotations

from rndf import ParseError

EXTRA = "interop"
"""The pyproject extra that installs the optional packages (``pip install ".[interop]"``)."""


class ImportFileError(ParseError):
    """A Lanelet2 OSM or CommonRoad XML file that cannot be read or holds no usable road
    network. ``str(e)`` is ``"FILE:LINE: message"`` (line 0 when the reader gives none), like an
    RNDF :class:`~rndf.ParseError`, so the CLI and the service report it the same way."""


class MissingExtraError(ImportError):
    """An optional package of the ``interop`` extra is not installed.

    package: the missing distribution (``lanelet2``, ``commonroad-io``, ...); what: what needed it.
    """

    def __init__(self, package: str, what: str) -> None:
        self.package = package
        self.what = what
        super().__init__(
            f"{what} needs the optional package {package!r}: install the {EXTRA!r} extra "
            f'(pip install "ssti-plan[{EXTRA}]", or pip install -e ".[{EXTRA}]" in a checkout)'
        )
