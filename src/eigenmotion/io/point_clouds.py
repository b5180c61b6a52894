"""Point clouds from files, one per frame: NumPy ``.npy`` arrays (n, 3) or PLY (ASCII or binary,
the ``x``, ``y``, ``z`` properties of its ``vertex`` element), as depth sensors and stereo
tools write them. A folder's files are the frames in the order of their names (numbers
sorted as numbers: ``frame_2`` before ``frame_10``)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError

CLOUD_SUFFIXES = (".npy", ".ply")

_PLY_TYPES = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}


def _natural(path: Path) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]


def cloud_files(folder: str | Path) -> list[Path]:
    """The cloud files of ``folder``, one per frame, in frame order."""
    folder = Path(folder)
    if not folder.is_dir():
        raise MotionFileError("no such folder of point clouds", folder)
    files = sorted((f for f in folder.iterdir() if f.suffix.lower() in CLOUD_SUFFIXES), key=_natural)
    if not files:
        raise MotionFileError(f"no point cloud files ({', '.join(CLOUD_SUFFIXES)}) in the folder", folder)
    return files


def read_point_cloud(path: str | Path) -> NDArray:
    """One frame's points (n, 3), float, metres as stored (rows with NaN or inf are dropped)."""
    path = Path(path)
    if path.suffix.lower() == ".npy":
        try:
            pts = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise MotionFileError(f"not a NumPy array file ({exc})", path) from exc
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.issubdtype(pts.dtype, np.number):
            raise MotionFileError(f"a point cloud must be a numeric array of shape (n, 3), got {pts.shape}", path)
        pts = pts.astype(float)
    elif path.suffix.lower() == ".ply":
        pts = _read_ply(path)
    else:
        raise MotionFileError(f"unknown point cloud format {path.suffix!r} (known: {', '.join(CLOUD_SUFFIXES)})", path)
    return pts[np.isfinite(pts).all(axis=1)]


def read_point_clouds(folder: str | Path) -> list[NDArray]:
    """Every frame's points of a folder (see :func:`cloud_files`)."""
    return [read_point_cloud(f) for f in cloud_files(folder)]


@dataclass
class _Element:
    name: str
    count: int
    props: list[tuple[str, str]] = field(default_factory=list)
    has_list: bool = False


def _read_ply(path: Path) -> NDArray:
    data = path.read_bytes()
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise MotionFileError("not a PLY file (no 'ply' magic or no 'end_header')", path, 1)
    body_at = data.index(b"\n", end) + 1
    header = data[:end].decode("ascii", errors="replace").splitlines()
    fmt: str | None = None
    elements: list[_Element] = []
    for number, line in enumerate(header, start=1):
        words = line.split()
        if not words or words[0] in ("ply", "comment", "obj_info"):
            continue
        if words[0] == "format":
            fmt = words[1] if len(words) > 1 else ""
            if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise MotionFileError(f"unknown PLY format {fmt!r}", path, number)
        elif words[0] == "element":
            if len(words) != 3 or not words[2].isdigit():
                raise MotionFileError(f"bad element line {line!r}", path, number)
            elements.append(_Element(words[1], int(words[2])))
        elif words[0] == "property":
            if not elements:
                raise MotionFileError("a property before any element", path, number)
            if len(words) >= 2 and words[1] == "list":
                elements[-1].has_list = True  # e.g. faces: fine after the vertices, unreadable before them in binary
                continue
            if len(words) != 3 or words[1] not in _PLY_TYPES:
                raise MotionFileError(f"bad property line {line!r}", path, number)
            elements[-1].props.append((words[2], _PLY_TYPES[words[1]]))
    if fmt is None:
        raise MotionFileError("no 'format' line in the PLY header", path)
    names = [e.name for e in elements]
    if "vertex" not in names:
        raise MotionFileError("no 'vertex' element in the PLY header", path)
    k = names.index("vertex")
    if any(e.has_list for e in elements[:k]) and fmt != "ascii":
        raise MotionFileError("a list property comes before the vertices; cannot read them", path)
    vertex = elements[k]
    props = [p for p, _ in vertex.props]
    missing = [c for c in "xyz" if c not in props]
    if missing:
        raise MotionFileError(f"the vertex element has no {', '.join(missing)} property", path)
    n = vertex.count
    if fmt == "ascii":
        lines = data[body_at:].decode("ascii", errors="replace").splitlines()
        skip = sum(e.count for e in elements[:k])
        rows = lines[skip : skip + n]
        if len(rows) < n:
            raise MotionFileError(f"{n} vertices announced, {len(rows)} found", path)
        first_line = len(header) + 2 + skip
        out = np.empty((n, 3))
        cols = [props.index(c) for c in "xyz"]
        for i, row in enumerate(rows):
            words = row.split()
            try:
                out[i] = [float(words[c]) for c in cols]
            except (ValueError, IndexError):
                raise MotionFileError(
                    f"vertex {i}: expected {len(props)} numbers, got {row!r}", path, first_line + i
                ) from None
        return out
    order = "<" if fmt == "binary_little_endian" else ">"
    before = sum(e.count * np.dtype([(p, order + t) for p, t in e.props]).itemsize for e in elements[:k])
    dtype = np.dtype([(p, order + t) for p, t in vertex.props])
    need = body_at + before + n * dtype.itemsize
    if len(data) < need:
        raise MotionFileError(f"{n} vertices announced, the file ends {need - len(data)} bytes early", path)
    rec = np.frombuffer(data, dtype=dtype, count=n, offset=body_at + before)
    return np.column_stack([rec[c].astype(float) for c in "xyz"])
