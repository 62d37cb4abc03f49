"""The parsers' entry points: text in (``parse_rndf``, ``parse_mdf``, ``parse``, which tells the
two apart) and files in (``read_bounded``, ``read_text``, ``load``), a model out."""

from __future__ import annotations

from pathlib import Path

from rndf._gc import gc_paused
from rndf.errors import ParseError, ParseWarning
from rndf.lexer import TokenLine, tokenize
from rndf.model import Mission, RoadNetwork
from rndf.parser.mdf import _MdfParser
from rndf.parser.network import _RndfParser
from rndf.parser.reader import _detect, _not_a_file


def _decode(data: bytes, filename: str) -> tuple[str, bool]:
    """UTF-8 (with or without BOM), falling back to Latin-1; returns (text, was_fallback)."""
    try:
        return data.decode("utf-8-sig"), False
    except UnicodeDecodeError:
        return data.decode("latin-1"), True





def _tokens(text: str, filename: str, strict: bool,
            warnings: list[ParseWarning]) -> list[TokenLine]:
    def warn(line: int, code: str, message: str) -> None:
        if strict:
            raise ParseError(f"{message} [{code}]", file=filename, line=line, code=code,
                             expected="strict DARPA RNDF/MDF syntax")
        warnings.append(ParseWarning(line, code, message))

    if not isinstance(text, str):
        raise ParseError(f"expected text, got {type(text).__name__}", file=filename, line=0)
    return tokenize(text, filename, warn, strict)


def parse_rndf(text: str, *, filename: str = "<string>", strict: bool = False) -> RoadNetwork:
    """Parse RNDF text into a :class:`RoadNetwork`.

    filename: used in messages and kept as ``RoadNetwork.source``.
    strict: raise the first tolerated deviation as a :class:`ParseError`.
    Raises :class:`ParseError` for malformed input (never another exception).
    """
    warnings: list[ParseWarning] = []
    with gc_paused():
        tokens = _tokens(text, filename, strict, warnings)
        if _detect(tokens) != "rndf":
            raise _not_a_file("rndf", filename, tokens)
        return _RndfParser(tokens, filename, strict, warnings).parse()


def parse_mdf(text: str, *, filename: str = "<string>", strict: bool = False) -> Mission:
    """Parse MDF text into a :class:`Mission` (see :func:`parse_rndf` for the arguments)."""
    warnings: list[ParseWarning] = []
    with gc_paused():
        tokens = _tokens(text, filename, strict, warnings)
        if _detect(tokens) != "mdf":
            raise _not_a_file("mdf", filename, tokens)
        return _MdfParser(tokens, filename, strict, warnings).parse()


def parse(text: str, *, filename: str = "<string>", strict: bool = False
          ) -> RoadNetwork | Mission:
    """Parse RNDF or MDF text, deciding by content (``RNDF_name`` vs ``MDF_name``)."""
    warnings: list[ParseWarning] = []
    with gc_paused():
        tokens = _tokens(text, filename, strict, warnings)
        kind = _detect(tokens)
        if kind == "rndf":
            return _RndfParser(tokens, filename, strict, warnings).parse()
        if kind == "mdf":
            return _MdfParser(tokens, filename, strict, warnings).parse()
    line, first = (tokens[0][0], " ".join(tokens[0][1])) if tokens else (1, "")
    raise ParseError("not an RNDF or MDF file: no 'RNDF_name' or 'MDF_name' header",
                     file=filename, line=line, text=first[:80],
                     expected="'RNDF_name' or 'MDF_name' near the start", code="not_rndf")


MAX_FILE_BYTES = 64 * 1024 * 1024
"""Largest RNDF/MDF file :func:`read_text` reads (the biggest real one is under 1 MB)."""


def read_bounded(path: str | Path, max_bytes: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``; ParseError (code ``io_error``,
    line 0) otherwise.

    A device (``/dev/zero``), a FIFO or a directory is refused at once, without blocking or
    reading forever, and so is a larger file. The file is opened non-blocking and read with a
    bound, so a file that changes after the check is still read no further than the limit.
    """
    import os
    import stat

    name = str(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(name, flags)
    except (OSError, ValueError) as e:
        msg = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
        raise ParseError(f"cannot read file: {msg}", file=name, line=0, code="io_error") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ParseError("not a regular file (a device, FIFO or directory)", file=name,
                             line=0, code="io_error")
        if st.st_size > max_bytes:
            raise ParseError(f"file is {st.st_size:,} bytes; at most {max_bytes:,} are read",
                             file=name, line=0, code="io_error")
        with os.fdopen(fd, "rb", closefd=True) as fh:
            fd = -1
            data = fh.read(max_bytes + 1)
    except OSError as e:
        raise ParseError(f"cannot read file: {e.strerror or e}", file=name, line=0,
                         code="io_error") from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > max_bytes:
        raise ParseError(f"file is larger than {max_bytes:,} bytes", file=name, line=0,
                         code="io_error")
    return data


def read_text(path: str | Path, *, max_bytes: int = MAX_FILE_BYTES
              ) -> tuple[str, list[ParseWarning]]:
    """Read a map file as text (UTF-8, falling back to Latin-1 with a warning); only a
    regular file of at most ``max_bytes`` (see :func:`read_bounded`)."""
    name = str(path)
    text, fallback = _decode(read_bounded(path, max_bytes), name)
    extra = [ParseWarning(1, "non_utf8", "file is not UTF-8; decoded as Latin-1")] if fallback \
        else []
    return text, extra


def load(path: str | Path, *, strict: bool = False) -> RoadNetwork | Mission:
    """Load an RNDF or MDF file, deciding by content. Raises :class:`ParseError`."""
    text, extra = read_text(path)
    if extra and strict:
        w = extra[0]
        raise ParseError(w.message, file=str(path), line=w.line, code=w.code)
    result = parse(text, filename=str(path), strict=strict)
    if extra:
        import dataclasses

        result = dataclasses.replace(result, warnings=tuple(extra) + result.warnings)
    return result
