"""Readers and writers: motion capture files in, :class:`~eigenmotion.Motion` out."""

from __future__ import annotations

from pathlib import Path

from ..errors import MotionFileError
from ..motion import Motion
from ..skeleton import Skeleton
from .acclaim import find_asf, load_acclaim, read_amc, read_asf
from .bvh import read_bvh, write_bvh
from .camera_files import read_camera, read_cameras, write_camera, write_cameras
from .cmu_mat import read_cmu_mat
from .point_clouds import read_point_cloud, read_point_clouds
from .rig_files import read_easymocap, read_qualisys, read_rig
from .rig_keypoints import RigKeypoints, combine_views, read_rig_keypoints

__all__ = [
    "MOTION_SUFFIXES",
    "RigKeypoints",
    "combine_views",
    "find_asf",
    "load_motion",
    "read_amc",
    "read_asf",
    "read_bvh",
    "read_camera",
    "read_cameras",
    "read_cmu_mat",
    "read_easymocap",
    "read_point_cloud",
    "read_point_clouds",
    "read_qualisys",
    "read_rig",
    "read_rig_keypoints",
    "write_bvh",
    "write_camera",
    "write_cameras",
]

MOTION_SUFFIXES = (".bvh", ".amc", ".bvh.gz", ".amc.gz")


def _kind(path: Path) -> str:
    name = path.name.lower()
    if name.endswith(".gz"):
        name = name[:-3]
    return name.rsplit(".", 1)[-1] if "." in name else ""


def load_motion(path: str | Path, skeleton: Skeleton | str | Path | None = None, **options) -> Motion:
    """Read a motion file (BVH, or AMC with its ASF) into a :class:`Motion`.

    Parameters
    ----------
    path : path
        ``.bvh`` or ``.amc`` (optionally gzipped).
    skeleton : Skeleton or path, optional
        For an AMC file: its ASF, or a skeleton already loaded. When omitted, the ASF beside it
        (``07.asf`` for ``07_01.amc``, or the only ``.asf`` in that folder) is used.
    **options
        ``unit=`` for BVH, ``fps=`` for AMC (default 120).

    Raises
    ------
    MotionFileError
        For any problem with the file, naming the file and line.
    """
    p = Path(path)
    kind = _kind(p)
    if kind == "bvh":
        if skeleton is not None:
            raise ValueError("skeleton= applies to AMC files only")
        return read_bvh(p, **options)
    if kind == "amc":
        return load_acclaim(p, skeleton, **options)
    raise MotionFileError(f"unknown motion file type {kind!r} (expected .bvh or .amc)", p)


def find_motion_files(paths) -> list[Path]:
    """Motion files among ``paths``; folders are searched recursively."""
    out: list[Path] = []
    for item in paths:
        p = Path(item)
        if p.is_dir():
            out.extend(sorted(f for f in p.rglob("*") if f.is_file() and f.name.lower().endswith(MOTION_SUFFIXES)))
        elif p.exists():
            out.append(p)
        else:
            raise MotionFileError("no such file or folder", p)
    return out
