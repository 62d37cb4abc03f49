"""Line tokenizer shared by the RNDF and MDF parsers.

Turns text into ``(line_number, tokens)`` pairs, dropping blank lines and ``/* ... */``
comments (the 2006 spec allows comments anywhere; a comment may span lines, an unterminated one is
an error). Delimiters may be any run of tabs and spaces. Lexical deviations from the spec (which
says tab-delimited ASCII) are reported once per kind, at their first line, with a count:

``crlf_line_endings``, ``space_delimited``, ``repeated_delimiters``, ``trailing_whitespace``,
``leading_whitespace``, ``missing_final_newline``, ``non_ascii``.
"""

from __future__ import annotations

from collections.abc import Callable
from itertools import compress

from rndf.errors import ParseError

TokenLine = tuple[int, list[str]]

_LEXICAL_MESSAGES = {
    "crlf_line_endings": "CRLF line endings",
    "space_delimited": "fields delimited by spaces instead of tabs",
    "repeated_delimiters": "repeated delimiters between fields",
    "trailing_whitespace": "trailing whitespace",
    "leading_whitespace": "leading whitespace",
    "non_ascii": "non-ASCII characters",
}


def tokenize(
    text: str,
    filename: str,
    warn: Callable[[int, str, str], None],
    strict: bool = False,
) -> list[TokenLine]:
    """Split ``text`` into token lines.

    warn(line, code, message) receives one call per lexical deviation kind (first line, with the
    number of affected lines in the message). With ``strict`` it is called at the first
    occurrence instead (and is expected to raise).
    """
    out: list[TokenLine] = []
    append = out.append
    first: dict[str, int] = {}
    count: dict[str, int] = {}

    def note(code: str, line: int) -> None:
        if code in count:
            count[code] += 1
        else:
            count[code] = 1
            first[code] = line
            if strict:
                warn(line, code, _LEXICAL_MESSAGES[code])

    if "\r\n" in text:
        note("crlf_line_endings", text.count("\n", 0, text.index("\r\n")) + 1)
        count["crlf_line_endings"] = text.count("\r\n")
        text = text.replace("\r\n", "\n")
    lines = text.split("\n")
    ascii_text = text.isascii()
    has_comments = "/*" in text or "*/" in text
    in_comment = 0  # line where an open multi-line comment started, 0 when none
    # visit only non-blank lines (most lines of the big files are blank); the filter runs in C
    nonblank = compress(range(1, len(lines) + 1), map(str.strip, lines))
    for i in nonblank:
        raw = lines[i - 1]
        had_comment = False
        if has_comments:
            if in_comment:
                end = raw.find("*/")
                if end < 0:
                    continue
                raw = " " * (end + 2) + raw[end + 2 :]
                in_comment = 0
                had_comment = True
            if "/*" in raw:
                parts = []
                pos = 0
                while True:
                    start = raw.find("/*", pos)
                    if start < 0:
                        parts.append(raw[pos:])
                        break
                    parts.append(raw[pos:start])
                    end = raw.find("*/", start + 2)
                    if end < 0:
                        in_comment = i
                        break
                    parts.append(" ")
                    pos = end + 2
                raw = "".join(parts)
                had_comment = True
            if "*/" in raw:
                raise ParseError(
                    "'*/' without a matching '/*'",
                    file=filename, line=i, text=raw.strip(),
                    expected="a comment opened with '/*'",
                )
        toks = raw.split()
        if not toks:
            continue
        if not ascii_text and not raw.isascii():
            note("non_ascii", i)
        orig = lines[i - 1] if had_comment else raw   # judge the edges on the file's own line
        if orig[0] in " \t":
            note("leading_whitespace", i)
        if orig[-1] in " \t":
            note("trailing_whitespace", i)
        if len(toks) > 1:
            core = raw.strip()
            if "\t".join(toks) != core:    # the spec's form is fields joined by single tabs
                if " " in core:
                    note("space_delimited", i)
                if len(core) - sum(map(len, toks)) != len(toks) - 1:
                    note("repeated_delimiters", i)
        append((i, toks))
    if in_comment:
        raise ParseError(
            "unterminated comment", file=filename, line=in_comment, text="/*",
            expected="'*/' closing the comment",
        )
    if text and not text.endswith("\n"):
        warn(len(lines), "missing_final_newline", "the file does not end with a newline")
    for code in sorted(first, key=first.__getitem__):
        n = count[code]
        warn(first[code], code, f"{_LEXICAL_MESSAGES[code]} on {n} line{'s' if n != 1 else ''}")
    return out
