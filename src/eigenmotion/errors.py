"""The one exception type that eigenmotion raises for bad input files and values."""

from __future__ import annotations

from pathlib import Path


class MotionFileError(ValueError):
    """A motion, keypoint, camera or model file could not be read.

    The message always names the file and, where known, the line (1-based)
    and the field that is wrong, so that a user can open the file and fix it.

    Attributes
    ----------
    path : str or None
        The file that was being read.
    line : int or None
        1-based line number of the offending text, when the format is line based.
    reason : str
        What was wrong, without the location prefix.
    """

    def __init__(self, reason: str, path: str | Path | None = None, line: int | None = None):
        self.path = None if path is None else str(path)
        self.line = line
        self.reason = reason
        where = ""
        if self.path is not None:
            where = self.path if line is None else f"{self.path}:{line}"
            where += ": "
        super().__init__(where + reason)
