"""A prior over body proportions: the canonical body's bone offsets, learned from real people.

Every subject of the canonical body model differs only in its rest offsets (18 joints x 3,
metres). Divided by the subject's stature they are proportions; their mean and covariance
over the training subjects (plus a small isotropic spread so that a body outside their span
stays possible) are a Gaussian prior on a new person's proportions. A tracker given only 2D
observations estimates the offsets of the person it sees against this prior, with the stature
fixed by the user's measured height.

Stature is a function of the bone lengths alone: an offset's direction is not a property of
the body (turning it and the joint's angle together leaves every posed joint where it was),
so a height defined on the rest pose would let a fit trade the size of the whole body for the
tilt of one bone. It is the legs' and trunk's lengths, each times the vertical part of the
canonical template's rest direction — head point above the mean of the toe points (balls of
the feet) — plus :data:`STATURE_ALLOWANCE_M` for the sole and the crown above the head point.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError
from ..retarget.canonical import CANONICAL_JOINTS, DIRECTIONS, PARENTS, canonical_skeleton
from ..skeleton import Skeleton

STATURE_ALLOWANCE_M = 0.10  # sole below the toe point and crown above the head point
MIN_STATURE_M, MAX_STATURE_M = 0.5, 2.6  # heights a person can have
_J = len(CANONICAL_JOINTS)


def _chain(joint: int) -> list[int]:
    out = []
    while joint > 0:
        out.append(joint)
        joint = int(PARENTS[joint])
    return out


def _stature_length_weights() -> NDArray:
    """(J,) w with stature = sum(w * bone lengths) + allowance."""
    w = np.zeros(_J)
    for j in _chain(CANONICAL_JOINTS.index("head")):
        w[j] += DIRECTIONS[j, 1]
    for toe in ("l_toe", "r_toe"):
        for j in _chain(CANONICAL_JOINTS.index(toe)):
            w[j] -= 0.5 * DIRECTIONS[j, 1]
    return w


STATURE_LENGTH_W = _stature_length_weights()


def stature_gradient(offsets: NDArray) -> NDArray:
    """(J, 3) d stature / d offsets."""
    off = np.asarray(offsets, float)
    return STATURE_LENGTH_W[:, None] * off / np.maximum(np.linalg.norm(off, axis=1, keepdims=True), 1e-12)


def stature(skel_or_offsets: Skeleton | NDArray) -> float:
    """Standing height (m) of a canonical skeleton (see the module notes)."""
    off = skel_or_offsets.offsets if isinstance(skel_or_offsets, Skeleton) else np.asarray(skel_or_offsets, float)
    if off.shape != (_J, 3):
        raise ValueError(f"stature needs canonical offsets ({_J}, 3), got {off.shape}")
    return float(STATURE_LENGTH_W @ np.linalg.norm(off, axis=1)) + STATURE_ALLOWANCE_M


def check_height(height: float, what: str = "height") -> float:
    h = float(height)
    if not np.isfinite(h) or not MIN_STATURE_M <= h <= MAX_STATURE_M:
        raise ValueError(f"{what} must be a person's height in metres ({MIN_STATURE_M}-{MAX_STATURE_M}), got {height}")
    return h


def with_offsets(base: Skeleton, offsets: NDArray) -> Skeleton:
    """``base`` with other rest offsets (every other field kept)."""
    return base.replace(offsets=offsets)


def offsets_at_stature(offsets: NDArray, height: float) -> NDArray:
    """Canonical offsets scaled (all alike) to a standing height of ``height``."""
    off = np.asarray(offsets, float)
    return off * (height - STATURE_ALLOWANCE_M) / (stature(off) - STATURE_ALLOWANCE_M)


def at_stature(skel: Skeleton, height: float) -> Skeleton:
    """The canonical skeleton scaled to a standing height of ``height``."""
    return with_offsets(skel, offsets_at_stature(skel.offsets, height))


@dataclass(frozen=True)
class BodyPrior:
    """Gaussian prior on the proportions (rest offsets / stature) of the canonical body.

    Attributes
    ----------
    mean : (J, 3) mean proportions (row 0, the root, is zero)
    cov : (3 (J - 1), 3 (J - 1)) covariance of the non-root proportions
    mean_stature : float, metres — of the people the prior was learned from
    subjects : names of those people
    """

    mean: NDArray
    cov: NDArray
    mean_stature: float
    subjects: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        n = 3 * (_J - 1)
        if np.shape(self.mean) != (_J, 3) or np.shape(self.cov) != (n, n):
            raise ValueError(f"a body prior needs mean ({_J}, 3) and cov ({n}, {n})")
        if not (np.all(np.isfinite(self.mean)) and np.all(np.isfinite(self.cov))):
            raise ValueError("a body prior must be finite")

    @classmethod
    def from_skeletons(
        cls, skeletons: Sequence[Skeleton], subjects: Sequence[str] = (), spread: float = 0.005
    ) -> BodyPrior:
        """Mean and covariance of the skeletons' proportions, plus ``spread``^2 on every
        coordinate (proportions of stature: 0.005 is ~8 mm on a 1.7 m person)."""
        if len(skeletons) < 2:
            raise ValueError("a body prior needs at least two skeletons")
        props = np.stack([s.offsets / stature(s) for s in skeletons])
        flat = props[:, 1:].reshape(len(props), -1)
        cov = np.cov(flat, rowvar=False) + spread**2 * np.eye(flat.shape[1])
        return cls(props.mean(0), cov, float(np.mean([stature(s) for s in skeletons])), tuple(subjects))

    @classmethod
    def from_motions(cls, motions: Iterable, exclude_subjects: Iterable[str] = ()) -> BodyPrior:
        """From (subject, motion file or Motion) pairs: each retargeted with its exact offsets
        (:func:`eigenmotion.retarget.retarget`), one skeleton per subject and file family."""
        from ..io import load_motion
        from ..retarget import retarget

        excluded = set(exclude_subjects)
        skels, names, seen = [], [], set()
        for subject, item in motions:
            if subject in excluded:
                continue
            motion = load_motion(item).without_leading_rest_frame() if isinstance(item, (str, Path)) else item
            fam_key = (subject, motion.skeleton.family, motion.skeleton.names)
            if fam_key in seen:
                continue
            seen.add(fam_key)
            skels.append(retarget(motion, exact=True).motion.skeleton)
            names.append(subject)
        return cls.from_skeletons(skels, names)

    @classmethod
    def bundled(cls, exclude_subjects: Iterable[str] = ()) -> BodyPrior:
        """The prior of the bundled CMU subjects (one trial per subject and file family),
        optionally leaving some subjects out (held-out evaluation)."""
        from .. import data

        excluded = tuple(sorted(set(exclude_subjects)))
        if not excluded:
            shipped = data.root().parent / BUNDLED_FILE
            if shipped.exists():
                return cls.load(shipped)
        return _bundled_cached(excluded)

    # ----------------------------------------------------------------- use
    def offsets(self, height: float | None = None) -> NDArray:
        """Mean offsets (J, 3) of a person of ``height`` (default: the prior's mean stature)."""
        return offsets_at_stature(self.mean, self.mean_stature if height is None else height)

    def skeleton(self, height: float | None = None) -> Skeleton:
        """The canonical skeleton of the mean proportions at ``height``."""
        return with_offsets(canonical_skeleton(), self.offsets(height))

    def whitening(self) -> NDArray:
        """W with W^T W = cov^-1 (rows: unit-variance residuals of the proportions)."""
        lam, vec = np.linalg.eigh(self.cov)
        return (vec / np.sqrt(np.maximum(lam, 1e-12))).T

    # ---------------------------------------------------------------- files
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        np.savez(path, mean=self.mean, cov=self.cov, mean_stature=self.mean_stature, subjects=np.array(self.subjects))
        return path

    @classmethod
    def load(cls, path: str | Path) -> BodyPrior:
        try:
            with np.load(path, allow_pickle=False) as z:
                return cls(z["mean"], z["cov"], float(z["mean_stature"]), tuple(str(s) for s in z["subjects"]))
        except (OSError, KeyError, ValueError) as exc:
            raise MotionFileError(f"not a body prior file: {exc}", path) from exc


BUNDLED_FILE = "body_prior.npz"
_CACHE: dict[tuple[str, ...], BodyPrior] = {}


def _bundled_cached(excluded: tuple[str, ...]) -> BodyPrior:
    if excluded not in _CACHE:
        from .. import data

        _CACHE[excluded] = BodyPrior.from_motions(((t.subject, t.path) for t in data.trials()), excluded)
    return _CACHE[excluded]
