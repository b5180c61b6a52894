"""Synchronised 2D keypoints of one person seen by several cameras: one keypoint file (or
OpenPose / Pose2Sim folder of per-frame JSON) per camera, read by
:func:`~eigenmotion.io.keypoints.read_keypoints` and checked against each other.

Frame t of every camera is the same instant. The cameras must hold the same layout and the
same frames; a camera may miss the person in some frames (NaN, confidence 0), and a camera
may hold more frames than the others only when those extra frames, at its end, have no
detection at all (they carry nothing; they are left out and a note says so). This is the
case of the Pose2Sim demo capture, whose cameras 3 and 4 hold two empty files more.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError
from .keypoints import Keypoints2D, read_keypoints


@dataclass(frozen=True)
class RigKeypoints:
    """One person's detections in C synchronised cameras.

    Attributes
    ----------
    points : (C, T, K, 2) pixels, NaN where a camera misses a joint or the person
    confidence : (C, T, K) in [0, 1] (0 where missing)
    joints : (K,) canonical joint index of each column
    layout : the keypoint layout (``coco17``, ``body25``, ...)
    cameras : (C,) the camera names, in the order of ``points``
    missing_frames : per camera, the frames without any detection
    notes : what was adjusted (frames left out), for the user
    """

    points: NDArray
    confidence: NDArray
    joints: NDArray
    layout: str
    cameras: tuple[str, ...]
    missing_frames: dict[str, list[int]] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    @property
    def n_frames(self) -> int:
        return self.points.shape[1]

    def view(self, name: str) -> Keypoints2D:
        """The detections of camera ``name`` alone."""
        c = self.cameras.index(name)
        return Keypoints2D(self.points[c], self.confidence[c], self.joints, self.layout, self.missing_frames[name])

    @property
    def frames_seen(self) -> NDArray:
        """(T,) how many cameras detect the person (any joint) in each frame."""
        return np.isfinite(self.points).all(-1).any(-1).sum(0)


def combine_views(views: Mapping[str, Keypoints2D], paths: Mapping[str, str | Path] | None = None) -> RigKeypoints:
    """The detections of several cameras (``views``: camera name -> its keypoints), checked:
    one layout, the same frames (see the module notes). ``paths`` name the files in errors."""
    if len(views) < 2:
        raise ValueError(f"multi-camera keypoints need at least two cameras, got {len(views)}")
    names = list(views)
    where = paths or {}
    first = names[0]
    ref = views[first]
    for n in names[1:]:
        kp = views[n]
        if kp.layout != ref.layout or not np.array_equal(kp.joints, ref.joints):
            raise MotionFileError(
                f"camera {n!r}: {kp.layout} keypoints, camera {first!r} has {ref.layout}; "
                "every camera needs the same layout",
                where.get(n),
            )
    counts = {n: len(views[n].points) for n in names}
    n_frames = min(counts.values())
    shortest = min(names, key=lambda n: counts[n])
    notes = []
    for n in names:
        extra = views[n].points[n_frames:]
        if len(extra) and np.isfinite(extra).all(-1).any():
            other = f" ({where[shortest]})" if shortest in where else ""
            raise MotionFileError(
                f"camera {n!r}: {counts[n]} frames, camera {shortest!r}{other} {n_frames}; the cameras must "
                "hold the same frames (only frames without any detection may trail)",
                where.get(n),
            )
        if len(extra):
            notes.append(
                f"camera {n!r}: its last {len(extra)} frames hold no detection and are left out "
                f"({n_frames} frames, as camera {shortest!r})"
            )
    points = np.stack([views[n].points[:n_frames] for n in names])
    conf = np.stack([views[n].confidence[:n_frames] for n in names])
    missing = {n: [t for t in views[n].missing_frames if t < n_frames] for n in names}
    if not np.isfinite(points).all(-1).any():
        raise MotionFileError("no keypoint is detected in any frame of any camera", where.get(first))
    return RigKeypoints(points, conf, ref.joints, ref.layout, tuple(names), missing, tuple(notes))


def read_rig_keypoints(
    sources: Sequence[tuple[str, str | Path]],
    layout: str | None = None,
    image_sizes: Mapping[str, tuple[int, int]] | None = None,
) -> RigKeypoints:
    """Read one keypoint file or folder per camera: ``sources`` are (camera name, path) pairs;
    ``image_sizes`` (camera name -> (width, height)) are needed for MediaPipe's normalised
    coordinates. Errors name the camera and its file."""
    views: dict[str, Keypoints2D] = {}
    paths: dict[str, str | Path] = {}
    for name, path in sources:
        if name in views:
            raise MotionFileError(f"camera {name!r} is given two keypoint sources", path)
        size = None if image_sizes is None else image_sizes.get(name)
        try:
            views[name] = read_keypoints(path, layout, image_size=size)
        except MotionFileError as exc:
            raise MotionFileError(f"camera {name!r}: {exc.reason}", exc.path, exc.line) from exc
        paths[name] = path
    return combine_views(views, paths)
