"""Checks made before any work: numbers at parse time (argparse ``type=`` functions, so that a
bad value is reported by argparse as ``argument --fps: ...`` with exit code 2), and the
optional extras a command needs."""

from __future__ import annotations

import argparse
import importlib.util
import math
from collections.abc import Callable
from pathlib import Path


class UsageError(ValueError):
    """A problem with how the command was called (an option, a missing extra), reported as one line."""


def _number(kind: type, text: str) -> float:
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {'an integer' if kind is int else 'a number'}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _checked(kind: type, ok: Callable[[float], bool], need: str) -> Callable[[str], float]:
    def parse(text: str):
        value = _number(kind, text)
        if not ok(value):
            raise argparse.ArgumentTypeError(f"{text} is out of range: must be {need}")
        return value

    parse.__name__ = f"{kind.__name__} ({need})"  # argparse names the type in some messages
    return parse


positive_int = _checked(int, lambda v: v >= 1, "an integer >= 1")
non_negative_int = _checked(int, lambda v: v >= 0, "an integer >= 0")
positive_float = _checked(float, lambda v: v > 0, "> 0")
non_negative_float = _checked(float, lambda v: v >= 0, ">= 0")
fraction = _checked(float, lambda v: 0 <= v < 1, "in [0, 1)")
variance_fraction = _checked(float, lambda v: 0 < v <= 1, "in (0, 1]")
integer = _checked(int, lambda v: True, "an integer")
elevation_deg = _checked(float, lambda v: -80 <= v <= 80, "an angle in [-80, 80] degrees")


def at_least(low: int) -> Callable[[str], float]:
    return _checked(int, lambda v: v >= low, f"an integer >= {low}")


def height_m(text: str) -> float:
    """A person's height in metres (0.5 to 2.5: a value in centimetres or feet is a mistake)."""
    value = _number(float, text)
    if not 0.5 <= value <= 2.5:
        raise argparse.ArgumentTypeError(f"{text} is out of range: a height in metres, 0.5 to 2.5")
    return value


def camera_height_m(text: str) -> float:
    """A camera's height above the floor in metres (0.05 to 100)."""
    value = _number(float, text)
    if not 0.05 <= value <= 100:
        raise argparse.ArgumentTypeError(f"{text} is out of range: a height above the floor in metres, 0.05 to 100")
    return value


def image_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` in pixels, both >= 1."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT (e.g. 1920x1080)") from None
    if w < 1 or h < 1:
        raise argparse.ArgumentTypeError(f"{text} is out of range: width and height must be >= 1")
    return w, h


def frame_range(text: str) -> tuple[int, int | None]:
    """``A:B`` (frames A to B - 1, the file's numbering from 0), ``A:`` or ``:B``."""
    start, sep, stop = text.partition(":")
    try:
        if not sep:
            raise ValueError
        a = int(start) if start.strip() else 0
        b = int(stop) if stop.strip() else None
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a frame range A:B (e.g. 0:240, 100: or :50)") from None
    if a < 0 or (b is not None and b <= a):
        raise argparse.ArgumentTypeError(f"{text} is out of range: need 0 <= A < B")
    return a, b


def cue_list(text: str) -> tuple[str, ...]:
    """Comma-separated cues, each one of joints, silhouette, flow, none repeated."""
    known = ("joints", "silhouette", "flow")
    cues = tuple(c.strip() for c in text.split(",") if c.strip())
    bad = [c for c in cues if c not in known]
    if not cues or bad:
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of {', '.join(known)}, got {text!r}")
    if len(set(cues)) != len(cues):
        raise argparse.ArgumentTypeError(f"a cue is named twice in {text!r}")
    return cues


def output_path(text: str) -> str:
    """An output file or folder name (checked further when planned, see :mod:`.outputs`)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an empty name; give a file or folder name")
    return text


EXTRAS = {
    "matplotlib": ("viz", "matplotlib"),
    "av": ("video", "PyAV"),
    "PIL": ("viz", "Pillow"),
}


def installed(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def require(module: str, what: str) -> None:
    """Raise :class:`UsageError` naming the pip command when the optional ``module`` is not installed."""
    extra, name = EXTRAS[module]
    if not installed(module):
        raise UsageError(f"{what} needs {name}, which is not installed: pip install 'eigenmotion[{extra}]'")


def existing_file(path: str | Path, option: str) -> Path:
    """An input file that must exist (checked before the work)."""
    p = Path(path)
    if not p.exists():
        raise UsageError(f"{option}: {p}: no such file")
    if p.is_dir():
        raise UsageError(f"{option}: {p}: is a folder, expected a file")
    return p
