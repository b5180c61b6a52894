"""Reading text files line by line with locations for error messages."""

from __future__ import annotations

import gzip
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import MotionFileError


def read_text(path: str | Path) -> str:
    """Whole file as text; ``.gz`` files are decompressed; non-UTF-8 bytes never fail."""
    p = Path(path)
    if not p.is_file():
        raise MotionFileError("file not found", p)
    try:
        raw = gzip.decompress(p.read_bytes()) if p.suffix == ".gz" else p.read_bytes()
    except (OSError, EOFError) as exc:
        raise MotionFileError(f"cannot read file: {exc}", p) from exc
    # Comments in real files carry stray Latin-1 bytes; numbers and keywords are ASCII.
    return raw.decode("utf-8", errors="replace")


@dataclass(frozen=True)
class Line:
    number: int
    text: str

    @property
    def words(self) -> list[str]:
        return self.text.split()


def lines_of(text: str, comment: str = "#") -> list[Line]:
    """Non-empty lines with comments stripped, keeping their 1-based numbers."""
    out = []
    for i, raw in enumerate(text.splitlines(), start=1):
        body = raw.split(comment, 1)[0].strip() if comment else raw.strip()
        if body:
            out.append(Line(i, body))
    return out


def to_float(word: str, path: str | Path, line: int, field: str) -> float:
    """A finite float, or a MotionFileError naming the file, line and field."""
    try:
        value = float(word)
    except ValueError:
        raise MotionFileError(f"{field}: {word!r} is not a number", path, line) from None
    if not math.isfinite(value):
        raise MotionFileError(f"{field}: value {word!r} is not finite", path, line)
    return value


def floats(words: list[str], path: str | Path, line: int, field: str) -> list[float]:
    return [to_float(w, path, line, field) for w in words]


def vec3(words: list[str], path: str | Path, line: int, field: str) -> list[float]:
    """Exactly three finite numbers."""
    if len(words) < 3:
        raise MotionFileError(f"{field} needs 3 numbers, got {len(words)}", path, line)
    return floats(words[:3], path, line, field)
