"""Map documents a client uploads: RNDF text, a Lanelet2 OSM map or a CommonRoad XML scenario.

The format is the one the client names (``format``) or what the text shows:
:func:`ssti_plan.interop.formats.content_format`, the detector the command line applies to
files (an XML root ``<osm`` is Lanelet2, ``<commonRoad`` CommonRoad, anything not XML RNDF).
Text is text: the document is checked here (no NUL or other control characters, no DTD or
entity declarations, the size caps of :mod:`ssti_plan.service.limits`), then written by the
service into a fresh temporary folder of its own, under the client's file name made safe, for
the readers of :mod:`ssti_plan.interop` (Lanelet2 reads only files); nothing the client sends
is opened as a path. Every problem is a :class:`rndf.ParseError` naming the client's file name
and the line (answered 422 ``parse_error``); a reader whose optional package is missing raises
:class:`~ssti_plan.interop.MissingExtraError` naming the ``interop`` extra (answered 501).
"""

from __future__ import annotations

import re
import tempfile
from dataclasses import replace
from pathlib import Path

from rndf import ParseError
from ssti_plan.api import PlannerError
from ssti_plan.interop import ImportedMap, content_format, load_imported, xml_root
from ssti_plan.service import limits as L
from ssti_plan.service.models import DocumentFormat

SUFFIX: dict[str, str] = {"rndf": ".rndf", "lanelet2": ".osm", "commonroad": ".xml"}
"""The file suffix of each format (default upload names, the run folder's map file)."""

LABEL = {"rndf": "RNDF", "lanelet2": "Lanelet2", "commonroad": "CommonRoad"}

_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")
_DTD = re.compile(r"<!(DOCTYPE|ENTITY)\b", re.IGNORECASE)
_SAFE_NAME = re.compile(r"[^A-Za-z0-9._-]+")


def default_name(fmt: str) -> str:
    """The file name of an upload that gives none: ``upload.rndf``, ``upload.osm``, ..."""
    return "upload" + SUFFIX[fmt]


def _line_of(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def document_format(text: str, given: str | None, name: str, field: str) -> DocumentFormat:
    """The format of an uploaded document: ``given`` when the client names one, else what
    :func:`~ssti_plan.interop.formats.content_format` finds in the text. Raises ParseError
    (file ``name``) for a document that is not text, or XML of neither map format."""
    bad = _CONTROL.search(text)
    if bad is not None:
        raise ParseError(f"{field}: not a text document (control character "
                         f"U+{ord(bad.group()):04X} at character {bad.start()}): a binary file?",
                         file=name, line=_line_of(text, bad.start()), code="not_text")
    by_root = content_format(text)   # the XML root alone
    if given == "rndf" and by_root is not None:
        raise ParseError(f"{field}: this is a {LABEL[by_root]} document (root element "
                         f"<{xml_root(text)}>), not RNDF text: send it as `text` (format "
                         f"{by_root!r} or none)", file=name, line=1, code="wrong_format")
    if given is not None:
        return given  # type: ignore[return-value]
    fmt = by_root or content_format(text, Path(name).suffix)
    if fmt is not None:
        return fmt
    root = xml_root(text)
    if root is not None:
        raise ParseError(f"{field}: an XML document with root element <{root}> is neither a "
                         "Lanelet2 map (<osm>) nor a CommonRoad scenario (<commonRoad>)",
                         file=name, line=1, code="unknown_format")
    return "rndf"


def check_size(text: str, fmt: str, field: str) -> None:
    """The size cap of the format: RNDF text :data:`~limits.MAX_RNDF_CHARS`, an XML document
    :data:`~limits.MAX_MAP_DOCUMENT_CHARS` (PlannerError naming the field, 422)."""
    cap = L.MAX_RNDF_CHARS if fmt == "rndf" else L.MAX_MAP_DOCUMENT_CHARS
    if len(text) > cap:
        raise PlannerError(f"{field}: {len(text)} characters of {fmt} text; at most {cap}",
                           field)


def load_document(text: str, fmt: DocumentFormat, name: str) -> ImportedMap:
    """The :class:`~ssti_plan.interop.ImportedMap` of a Lanelet2 or CommonRoad document
    (``fmt`` not ``rndf``), read from a temporary file of the service's own; ``name`` is the
    client's file name, the one every error names (and, made safe, the temporary file's, so the
    map is named as ``ssti-plan map info FILE`` names it)."""
    dtd = _DTD.search(text)
    if dtd is not None:
        raise ParseError(f"<!{dtd.group(1).upper()}> declarations are not accepted in an "
                         "uploaded map (a map needs no DTD or entities)", file=name,
                         line=_line_of(text, dtd.start()), code="dtd")
    safe = _SAFE_NAME.sub("_", Path(name).name).strip("._") or "upload"
    if not safe.lower().endswith(SUFFIX[fmt]):
        safe += SUFFIX[fmt]
    with tempfile.TemporaryDirectory(prefix="ssti-map-") as tmp:
        path = Path(tmp) / safe
        path.write_text(text, "utf-8")
        try:
            imported = load_imported(path)
        except ParseError as exc:  # ImportFileError: the temporary path becomes the client's name
            raise ParseError(exc.message.replace(str(path), name).replace(tmp, "."),
                             file=name, line=exc.line, code=exc.code) from None
    return replace(imported, source=name)
