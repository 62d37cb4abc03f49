"""RNDF and MDF parsers (DARPA Urban Challenge formats, 2006/2007 spec, plus real-file deviations).

Tolerant by default: every deviation listed in docs/rndf.md becomes a :class:`ParseWarning`
(line, code, message) on the result; ``strict=True`` raises the first one as a
:class:`ParseError`. Real errors always raise :class:`ParseError` (file, line, offending text,
what was expected); no other exception type escapes and nothing is silently dropped without a
warning.

Parsing is two-phase: a structural pass over the token lines collects raw values into plain lists;
then all coordinates are projected in one vectorised pyproj call and the frozen model is built.

One module per part: ``reader`` (keywords, file-kind detection, field readers and diagnostics),
``points`` (point lines), ``sections`` (segments, lanes, zones, perimeters, spots),
``network`` (the RNDF's top level and the build of the model), ``mdf`` (the MDF), ``entry``
(text and files in, a model out).
"""

from rndf.parser.entry import (
    MAX_FILE_BYTES,
    load,
    parse,
    parse_mdf,
    parse_rndf,
    read_bounded,
    read_text,
)
from rndf.parser.reader import (
    LOCAL_XY_LIMIT_M,
    MAX_WARNINGS_PER_CODE,
    STANFORD_BLOCKS,
    STANFORD_KEYWORDS,
)

__all__ = [
    "LOCAL_XY_LIMIT_M",
    "MAX_FILE_BYTES",
    "MAX_WARNINGS_PER_CODE",
    "STANFORD_BLOCKS",
    "STANFORD_KEYWORDS",
    "load",
    "parse",
    "parse_mdf",
    "parse_rndf",
    "read_bounded",
    "read_text",
]
