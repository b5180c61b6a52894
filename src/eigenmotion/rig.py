"""A rig: several calibrated cameras in one world, and the one turn from that world into the tracker's.

The tracker's world is Y up with the floor at y = 0 (:mod:`eigenmotion.glossary`); a
calibration's world is whatever its system chose (Qualisys and Pose2Sim: Z up, metres, the
floor at z = 0). A :class:`Rig` keeps its cameras in their own world and holds one rigid
transform into the tracker's world,

    x_track = R_track_world @ x_world + t_track_world,

applied once each way: :meth:`Rig.tracking_cameras` gives the cameras as the tracker sees
them (the observation terms are built from those), :meth:`Rig.to_world` turns tracked points
back into the rig's world. Files are read by :func:`eigenmotion.io.read_rig`.

Examples
--------
>>> import numpy as np
>>> from eigenmotion.cameras import Camera
>>> a = Camera.look_at([4, 0, 1.5], [0, 0, 1], 800, up=(0, 0, 1))
>>> b = Camera.look_at([0, 4, 1.5], [0, 0, 1], 800, up=(0, 0, 1))
>>> rig = Rig.from_cameras([a, b], up="z", names=["a", "b"])
>>> rig.to_tracking(np.array([0.0, 0.0, 1.0]))  # the world's z is the tracker's y
array([0., 1., 0.])
>>> x = np.array([0.3, -0.2, 1.1])
>>> bool(np.allclose(rig.tracking_cameras()[0].project(rig.to_tracking(x)), a.project(x)))
True
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from .cameras import Camera

UP_AXES = ("x", "y", "z", "-x", "-y", "-z")


def up_rotation(up: str) -> NDArray:
    """The rotation ``R_track_world`` (3, 3) that turns the world axis ``up`` into the tracker's
    +y by permuting (and, for a negative axis, flipping) the axes — exact, no rounding: for
    ``"z"`` the tracker's (x, y, z) are the world's (y, z, x)."""
    if up not in UP_AXES:
        raise ValueError(f"up must be one of {', '.join(UP_AXES)}, got {up!r}")
    i = "xyz".index(up[-1])
    s = -1.0 if up.startswith("-") else 1.0
    e = np.eye(3)
    y = s * e[i]
    z = e[(i + 1) % 3]
    return np.stack([np.cross(y, z), y, z]) + 0.0  # + 0.0: no negative zeros


def image_up_axis(cameras: Sequence[Camera], tolerance_deg: float = 30.0) -> str | None:
    """The world axis (one of :data:`UP_AXES`) nearest to the cameras' mean image-up direction
    (each camera's -y axis in the world), or None when that direction lies more than
    ``tolerance_deg`` from every axis (cameras rolled, or a tilted world)."""
    ups = np.array([-c.R_cam_world[1] for c in cameras])
    mean = ups.mean(0)
    if np.linalg.norm(mean) < 1e-9:
        return None
    mean /= np.linalg.norm(mean)
    k = int(np.argmax(np.abs(mean)))
    if np.degrees(np.arccos(min(1.0, abs(mean[k])))) > tolerance_deg:
        return None
    return ("" if mean[k] > 0 else "-") + "xyz"[k]


@dataclass(frozen=True, eq=False)
class Rig:
    """Named cameras in one world, and the transform into the tracker's Y-up world.

    Attributes
    ----------
    cameras : tuple of Camera, in the rig's own world (``x_cam = R_cam_world @ x_world + t_cam_world``)
    R_track_world : (3, 3) rotation of the rig's world into the tracker's
    t_track_world : (3,) metres
    up : the rig world's up axis (one of :data:`UP_AXES`) the transform was built from, or ""
    source : the file it was read from
    notes : what the reader had to assume (e.g. an image size missing from the file)
    """

    cameras: tuple[Camera, ...]
    R_track_world: NDArray = field(default_factory=lambda: np.eye(3))
    t_track_world: NDArray = field(default_factory=lambda: np.zeros(3))
    up: str = ""
    source: str = ""
    notes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        cams = tuple(self.cameras)
        if len(cams) < 2:
            raise ValueError(f"a rig needs at least two cameras, got {len(cams)}")
        names = [c.name for c in cams]
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise ValueError(f"camera names must differ: {', '.join(map(repr, twice))} given twice")
        r = np.asarray(self.R_track_world, float)
        t = np.asarray(self.t_track_world, float)
        if r.shape != (3, 3) or t.shape != (3,) or not (np.all(np.isfinite(r)) and np.all(np.isfinite(t))):
            raise ValueError("R_track_world must be a finite (3, 3) rotation and t_track_world a finite (3,) vector")
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-9) or np.linalg.det(r) < 0:
            raise ValueError("R_track_world must be a rotation matrix")
        for name, value in (
            ("cameras", cams),
            ("R_track_world", r),
            ("t_track_world", t),
            ("notes", tuple(self.notes)),
        ):
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
            object.__setattr__(self, name, value)

    @classmethod
    def from_cameras(
        cls,
        cameras: Sequence[Camera],
        up: str = "y",
        names: Sequence[str] | None = None,
        source: str = "",
        notes: Sequence[str] = (),
    ) -> Rig:
        """A rig of ``cameras`` whose world has ``up`` (one of :data:`UP_AXES`) as its up axis;
        ``names`` renames the cameras."""
        cams = list(cameras)
        if names is not None:
            if len(names) != len(cams):
                raise ValueError(f"{len(names)} names for {len(cams)} cameras")
            cams = [replace(c, name=str(n)) for c, n in zip(cams, names, strict=True)]
        return cls(tuple(cams), up_rotation(up), np.zeros(3), up, source, tuple(notes))

    # ---------------------------------------------------------------- cameras
    @property
    def names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cameras)

    def __len__(self) -> int:
        return len(self.cameras)

    def index(self, name: str) -> int:
        if name not in self.names:
            raise KeyError(f"no camera named {name!r} in the rig (cameras: {', '.join(self.names)})")
        return self.names.index(name)

    def camera(self, name: str) -> Camera:
        return self.cameras[self.index(name)]

    def select(self, names: Sequence[str]) -> Rig:
        """The rig of the cameras ``names`` (in that order), same world and transform."""
        return replace(self, cameras=tuple(self.camera(n) for n in names))

    # ---------------------------------------------------------------- the one transform
    def to_tracking(self, points: NDArray) -> NDArray:
        """Rig-world points (..., 3) in the tracker's world."""
        return np.asarray(points, float) @ self.R_track_world.T + self.t_track_world

    def to_world(self, points: NDArray) -> NDArray:
        """Tracker-world points (..., 3) in the rig's world."""
        return (np.asarray(points, float) - self.t_track_world) @ self.R_track_world

    @property
    def world_from_tracking(self) -> NDArray:
        """(4, 4) homogeneous transform taking tracker-world points to the rig's world."""
        out = np.eye(4)
        out[:3, :3] = self.R_track_world.T
        out[:3, 3] = -self.R_track_world.T @ self.t_track_world
        return out

    def tracking_cameras(self) -> tuple[Camera, ...]:
        """The cameras seen from the tracker's world: x_cam = R x_world + t with
        x_world = R_track_world^T (x_track - t_track_world)."""
        out = []
        for c in self.cameras:
            r = c.R_cam_world @ self.R_track_world.T
            out.append(replace(c, R_cam_world=r, t_cam_world=c.t_cam_world - r @ self.t_track_world))
        return tuple(out)
