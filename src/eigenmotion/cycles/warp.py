"""Piecewise-linear time warps that align key postures, and slerp resampling.

A warp maps phase ``mu`` in [0, 1] to source time (fractional frames) by linear pieces
between key postures. Rotation-vector joints are resampled by quaternion slerp between the
two nearest frames; Euler channels (hinges, two-axis joints, root heading) linearly, which is
the same thing for one axis.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ..skeleton import ROTVEC, Skeleton


def warp_times(key_frames: NDArray, key_phases: NDArray, phases: NDArray) -> NDArray:
    """Source frame (fractional) of each phase, piecewise linear through the key postures."""
    kf = np.asarray(key_frames, float)
    kp = np.asarray(key_phases, float)
    if kf.shape != kp.shape or len(kf) < 2:
        raise ValueError("need matching key frames and key phases, at least two")
    if np.any(np.diff(kf) <= 0) or np.any(np.diff(kp) <= 0):
        raise ValueError(f"key frames {kf.tolist()} and phases {kp.tolist()} must increase")
    return np.interp(phases, kp, kf)


def _rotvec_blocks(skel: Skeleton) -> list[int]:
    return [int(skel.dof_start[j]) for j in range(1, skel.n_joints) if skel.joint_axes[j] == ROTVEC]


def continuous_rotvecs(v: NDArray) -> NDArray:
    """Choose, frame by frame, the rotation vector (v or its 2*pi twin) nearest the previous one."""
    out = v.copy()
    for t in range(1, len(out)):
        th = np.linalg.norm(out[t])
        if th < 1e-9:
            continue
        twin = out[t] * (1.0 - 2.0 * np.pi / th)
        if np.linalg.norm(twin - out[t - 1]) < np.linalg.norm(out[t] - out[t - 1]):
            out[t] = twin
    return out


def resample_angles(skel: Skeleton, angles: NDArray, times: NDArray) -> NDArray:
    """Joint angles (T, D) at fractional frame ``times`` (S,): slerp for rotation vectors."""
    t = np.clip(np.asarray(times, float), 0, len(angles) - 1)
    i0 = np.minimum(np.floor(t).astype(int), len(angles) - 2) if len(angles) > 1 else np.zeros(len(t), int)
    i1 = np.minimum(i0 + 1, len(angles) - 1)
    w = (t - i0)[:, None]
    out = (1 - w) * angles[i0] + w * angles[i1]
    for s in _rotvec_blocks(skel):
        r0 = Rotation.from_rotvec(angles[i0, s : s + 3])
        r1 = Rotation.from_rotvec(angles[i1, s : s + 3])
        delta = (r0.inv() * r1).as_rotvec()  # shortest arc from r0 to r1
        rv = (r0 * Rotation.from_rotvec(delta * w)).as_rotvec()
        out[:, s : s + 3] = continuous_rotvecs(rv)
    return out
