"""Parse errors and structured warnings.

Every problem found in an RNDF or MDF is reported with the file name and the 1-based line
number. Tolerated deviations from the DARPA spec become :class:`ParseWarning` records on the
parsed object; with ``strict=True`` the first one is raised as a :class:`ParseError` instead.
"""

from __future__ import annotations

from dataclasses import dataclass


class ParseError(ValueError):
    """A malformed RNDF/MDF (or an id string).

    Attributes:
        file: the file name (``"<string>"`` when parsing text).
        line: the 1-based line number (0 when not tied to a line, e.g. ``WaypointId.parse``).
        text: the offending text (a token or the whole line).
        expected: what the parser expected there.
        message: the message without the ``FILE:LINE:`` prefix.

    ``str(e)`` is ``"FILE:LINE: message"``. It subclasses ``ValueError`` so a bad id string given
    to ``WaypointId.parse`` is also an ordinary value error.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str = "<string>",
        line: int = 0,
        text: str = "",
        expected: str = "",
        code: str = "error",
    ) -> None:
        self.message = message
        self.file = file
        self.line = line
        self.text = text
        self.expected = expected
        self.code = code
        super().__init__(self._render())

    def _render(self) -> str:
        msg = self.message
        if self.expected and "expected" not in msg:
            msg = f"{msg} (expected {self.expected})"
        return f"{self.file}:{self.line}: {msg}"

    def at(self, file: str, line: int) -> ParseError:
        """A copy of this error placed at ``file:line`` (used when an id error surfaces inside a
        file)."""
        return ParseError(
            self.message, file=file, line=line, text=self.text, expected=self.expected,
            code=self.code,
        )

    def __reduce__(self):  # keep pickling (multiprocessing) working with keyword-only args
        return (_rebuild, (self.message, self.file, self.line, self.text, self.expected, self.code))


def _rebuild(message: str, file: str, line: int, text: str, expected: str, code: str) -> ParseError:
    return ParseError(message, file=file, line=line, text=text, expected=expected, code=code)


@dataclass(frozen=True, slots=True)
class ParseWarning:
    """A tolerated deviation from the spec.

    line: the 1-based line of the (first) occurrence.
    code: a stable machine-readable code (see docs/rndf.md for the list).
    message: human-readable detail.
    """

    line: int
    code: str
    message: str

    def to_json(self) -> dict[str, object]:
        return {"line": self.line, "code": self.code, "message": self.message}

    def format(self, file: str) -> str:
        """``"FILE:LINE: warning[code]: message"``."""
        return f"{file}:{self.line}: warning[{self.code}]: {self.message}"
