"""``FormatError``: a file that cannot be read, with where the reader stopped."""

from __future__ import annotations

import os


class FormatError(ValueError):
    """A malformed input file. The message names the file and the line or byte offset.

    Attributes:
        path: the file, as given.
        line: 1-based line number (text formats), or ``None``.
        offset: 0-based byte offset (binary formats, token streams), or ``None``.
        reason: the message without the location prefix.
    """

    def __init__(self, path, reason: str, *, line: int | None = None, offset: int | None = None):
        self.path = os.fspath(path)
        self.line = line
        self.offset = offset
        self.reason = reason
        where = self.path
        if line is not None:
            where += f": line {line}"
        if offset is not None:
            where += f": byte {offset}"
        super().__init__(f"{where}: {reason}")
