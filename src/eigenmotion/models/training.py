"""From motion capture to a learned motion model.

Each trial is stripped of an artificial first rest frame, retargeted onto the canonical body
model, cut into cycles (walk, run) or swings (golf) at detected key postures, time-normalised
by a piecewise-linear warp and resampled (slerp) to a fixed number of samples. PCA of those
aligned motions is the model. The trials are :class:`~eigenmotion.Motion` objects; files and
folders of them are read by :func:`eigenmotion.pipelines.learn`.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from itertools import pairwise
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .._threads import one_blas_thread
from ..cycles import (
    Cycle,
    CycleDetectionError,
    detect_cycles,
    detect_swing,
    foot_contact,
    resample_angles,
    warp_times,
)
from ..errors import MotionFileError
from ..motion import Motion
from ..retarget import retarget
from ..retarget.canonical import canonical_skeleton, mirror_motion
from ..retarget.families import detect_family
from .motion_model import MotionModel
from .outliers import Rejection, find_spike, reconstruction_outliers
from .pca import PCAMotionModel, sample_phases

CYCLIC_ACTIVITIES = {"walk", "run", "jog"}
DEFAULT_SAMPLES = {True: 33, False: 200}


def is_cyclic(activity: str) -> bool:
    parts = activity.split("+")
    return all(p in CYCLIC_ACTIVITIES for p in parts)


def trial_name(item: Path | Motion) -> str:
    """``07_01`` for ``07_01.amc``, or the part after ``#`` of a Motion's source (``file.mat#35_02``)."""
    if isinstance(item, Motion):
        src = item.source or "motion"
        return src.split("#", 1)[1] if "#" in src else Path(src).name.split(".")[0]
    return item.name.split(".")[0]


def subject_of(item: Path | Motion) -> str:
    """CMU naming: ``07_01`` is subject 07; otherwise the file's folder name."""
    stem = trial_name(item)
    if "_" in stem:
        return stem.split("_")[0]
    return Path(item.source or "").parent.name if isinstance(item, Motion) else item.parent.name


@dataclass
class TrainingSegment:
    """One cycle or swing of a training trial, time-normalised: a training motion of the model."""

    trial: str
    subject: str
    family: str
    label: str
    keys: tuple[int, ...]
    angles: NDArray  # (S, D)
    root_velocity: NDArray  # (S, 4)
    duration: float
    mirrored: bool = False
    contact: NDArray | None = None  # (S, 4) fraction of each foot point's contact at each sample


@dataclass
class LearnReport:
    """What learning did: the segments used, trials skipped (and why), the bad cycles found
    (rejected, or kept on request), retargeting errors, time."""

    segments: list[TrainingSegment] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)
    retarget_mm: dict[str, list[float]] = field(default_factory=dict)
    seconds: float = 0.0
    rejected: list[Rejection] = field(default_factory=list)


def root_velocity(motion: Motion) -> NDArray:
    """Per frame: forward, lateral, up velocity (m/s) in the heading frame, heading rate (rad/s)."""
    # heading: the root's rotation about the vertical (first for the canonical "yxz" root)
    yaw = motion.root_rotation[:, motion.skeleton.root_axes.index("y")]
    v = np.gradient(motion.root_position, axis=0) * motion.fps
    fwd = v[:, 0] * np.sin(yaw) + v[:, 2] * np.cos(yaw)
    lat = v[:, 0] * np.cos(yaw) - v[:, 2] * np.sin(yaw)
    return np.stack([fwd, lat, v[:, 1], np.gradient(yaw) * motion.fps], axis=1)


def normalise(
    motion: Motion,
    cycle: Cycle,
    key_phases: Sequence[float],
    n_samples: int,
    cyclic: bool,
    contact: NDArray | None = None,
):
    """Angles (S, D), root velocity (S, 4) and, given per-frame ``contact`` (T, 4), the contact
    fraction (S, 4, else None) of one cycle / swing at the model's sample phases."""
    mu = sample_phases(n_samples, cyclic)
    phases = np.asarray(cycle.phases or key_phases, float)
    if cyclic and phases[0] > 0:
        mu = np.where(mu < phases[0], mu + 1.0, mu)
    times = warp_times(np.asarray(cycle.keys, float), phases, mu)
    angles = resample_angles(motion.skeleton, motion.angles, times)
    vel = root_velocity(motion)
    rv = np.stack([np.interp(times, np.arange(len(vel)), vel[:, c]) for c in range(4)], axis=1)
    if contact is None:
        return angles, rv, None
    frames = np.arange(len(contact))
    fraction = np.stack([np.interp(times, frames, contact[:, c].astype(float)) for c in range(contact.shape[1])], 1)
    return angles, rv, fraction


@dataclass
class PreparedTrial:
    """A trial ready to be cut: its motion (canonical or native), family, retargeting error and
    how many leading frames were dropped (file frame = motion frame + ``trimmed``)."""

    motion: Motion
    family: str
    retarget_mm: float | None
    trimmed: int


def prepare_trial(raw: Motion, native: bool = False) -> PreparedTrial:
    """Drop an artificial first rest pose, and retarget (unless ``native``). A file is read
    first: ``prepare_trial(eigenmotion.load_motion(path))``."""
    if not isinstance(raw, Motion):
        raise TypeError(f"prepare_trial takes a Motion, got {type(raw).__name__} (read files with load_motion)")
    motion = raw.without_leading_rest_frame()
    trimmed = len(raw) - len(motion)
    if native:
        unwrapped = replace(
            motion, angles=np.unwrap(motion.angles, axis=0), root_rotation=np.unwrap(motion.root_rotation, axis=0)
        )
        return PreparedTrial(unwrapped, detect_family(motion.skeleton), None, trimmed)
    res = retarget(motion)
    return PreparedTrial(res.motion, res.family, res.mean_error_mm, trimmed)


def _detect(motion: Motion, cyclic: bool) -> list[Cycle]:
    """The cycles (cyclic) or the one swing (acyclic) found in a motion."""
    return detect_cycles(motion) if cyclic else [detect_swing(motion)]


def _given_cuts(keys: list, trimmed: int, cyclic: bool, n_frames: int, where: str) -> list[Cycle]:
    cuts = []
    for k in keys:
        frames = [int(v) - trimmed for v in k]
        need = 3 if cyclic else None
        if (need and len(frames) != need) or len(frames) < 2:
            raise ValueError(f"{where}: key frames {k} must be {need or 'at least 2'} frame numbers")
        if any(b <= a for a, b in pairwise(frames)) or frames[0] < 0 or frames[-1] >= n_frames:
            raise ValueError(f"{where}: key frames {k} must increase and lie inside the motion")
        cuts.append(Cycle(tuple(frames), (0.0, 0.5, 1.0) if cyclic else ()))
    return cuts


@one_blas_thread()  # small matrices: threads only cost time
def learn_motions(
    trials: Sequence[Motion | Path | tuple[str, Motion | Path]],
    activity: str,
    n_samples: int | None = None,
    variance: float = 0.9,
    n_components: int | None = None,
    cyclic: bool | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    key_frames: dict[str, list[list[int]]] | None = None,
    native: bool = False,
    mirror: bool = False,
    read: Callable[[Path], Motion] | None = None,
    keep_outliers: bool = False,
    prepare: Callable[[Path | Motion], PreparedTrial] | None = None,
) -> tuple[MotionModel, LearnReport]:
    """Learn a motion model from motion-capture trials.

    Parameters
    ----------
    trials : Motions, or (label, Motion) pairs
        The training trials (read by :mod:`eigenmotion.io`, e.g. :func:`eigenmotion.load_motion`
        or :func:`eigenmotion.io.read_cmu_mat`). A label names the activity of its trials in a
        multi-activity model (``activity="walk+run"``); by default the label is ``activity``.
        With ``read``, a trial may also be a file path.
    activity : str
        ``walk``, ``run``, ``golf``, ``walk+run``... Cyclic unless told otherwise for unknown names.
    n_samples : int, optional
        N (default 33 for cyclic, 200 for acyclic motions).
    variance, n_components
        Choose m: given, or smallest with Q(m) >= variance.
    key_frames : dict, optional
        User key postures overriding detection: trial name (``"07_01"``) -> list of cycles, each
        the file's frame numbers of its key postures (cyclic: left foot ahead, right foot ahead,
        left foot ahead again; golf: begin, top, hit, finish).
    native : bool
        Learn on the trials' own joint angles instead of the canonical body model. All trials
        must then share one skeleton layout (one family); such models can be sampled and
        reported, while tracking and evaluation need canonical models.
    mirror : bool
        Also learn from every trial reflected left-to-right (:func:`mirror_motion`): twice the
        motions, and styles free of the training subjects' own left-right asymmetries. Mirrored
        cycles keep their trial's name (so leaving a trial out leaves its mirror out too) and
        are marked ``"mirrored": True`` in the model's training list. Canonical models only.
    read : callable, optional
        Turns a trial given as a file path into a Motion, as learning reaches it (one file in
        memory at a time); a :class:`~eigenmotion.MotionFileError` it raises skips the trial.
        :func:`eigenmotion.pipelines.learn` passes :func:`eigenmotion.load_motion`.
    keep_outliers : bool
        Keep the bad cycles that are found (they are reported either way). Before PCA, every
        cycle or swing is checked for joint-angle spikes (:func:`~eigenmotion.models.outliers.find_spike`)
        and then against the eigen-motions of the other trials
        (:func:`~eigenmotion.models.outliers.reconstruction_outliers`); by default the cycles
        found are left out (``report.rejected`` lists each with its reason).
    prepare : callable, optional
        Turns a trial (file path or Motion) into its :class:`PreparedTrial` instead of
        ``prepare_trial(read(path))``: a cache of retargeted trials
        (:mod:`eigenmotion.pipelines` keeps one on disk). Not with ``native``.

    Warns
    -----
    UserWarning
        For every trial that is skipped (unreadable, not retargetable, no cycle found), by name,
        and for every bad cycle found.
    """
    started = time.perf_counter()
    cyc = is_cyclic(activity) if cyclic is None else cyclic
    n = n_samples or DEFAULT_SAMPLES[cyc]
    if n < 4:
        raise ValueError(f"n_samples must be at least 4, got {n}")
    s = n - 1 if cyc else n
    files: list[tuple[str, Path | Motion]] = [src if isinstance(src, tuple) else (activity, src) for src in trials]
    unread = [item for _, item in files if not isinstance(item, Motion)]
    if unread and read is None:
        raise TypeError(f"trials must be Motions, got {unread[0]!r} (files and folders: eigenmotion.pipelines.learn)")
    report = LearnReport()
    prepared: list[tuple[str, Path | Motion, Motion, str, list[Cycle], bool, int]] = []
    for i, (label, f) in enumerate(files):
        trial = trial_name(f)
        if progress:
            progress(i, len(files), trial)
        try:
            if prepare is not None and not native:
                prep = prepare(f)
            else:
                if isinstance(f, Motion):
                    raw = f
                else:
                    assert read is not None  # checked above
                    raw = read(f)
                prep = prepare_trial(raw, native)
            if prep.retarget_mm is not None:
                report.retarget_mm.setdefault(prep.family, []).append(prep.retarget_mm)
            canon = prep.motion
            if key_frames and trial in key_frames:
                cuts = _given_cuts(key_frames[trial], prep.trimmed, cyc, len(canon), trial)
            else:
                cuts = _detect(canon, cyc)
            if (
                native
                and prepared
                and (
                    canon.skeleton.names != prepared[0][2].skeleton.names
                    or canon.skeleton.joint_axes != prepared[0][2].skeleton.joint_axes
                )
            ):
                raise MotionFileError("native learning needs one skeleton layout; this trial's differs", trial)
        except (MotionFileError, CycleDetectionError) as exc:
            reason = str(exc)
            where = str(f) if isinstance(f, Path) else (f.source or trial)
            report.skipped.append((where, reason))
            warnings.warn(f"skipping {where}: {reason}", stacklevel=3)
            continue
        prepared.append((label, f, canon, prep.family, cuts, False, prep.trimmed))
        if mirror and not native:
            flipped = mirror_motion(canon)
            try:  # the mirror's cycles are its own: the other foot leads
                flip_cuts = _detect(flipped, cyc)
            except CycleDetectionError as exc:
                report.skipped.append((f"{trial} (mirrored)", str(exc)))
                continue
            prepared.append((label, f, flipped, prep.family, flip_cuts, True, prep.trimmed))
    if progress:
        progress(len(files), len(files), "")
    if cyc:
        key_phases = [0.0, 0.5, 1.0]
    else:
        fractions = [
            np.subtract(c.keys, c.keys[0]) / (c.keys[-1] - c.keys[0]) for *_, cuts, _, _ in prepared for c in cuts
        ]
        key_phases = np.mean(fractions, axis=0).tolist() if fractions else []
    found: list[Rejection] = []
    trimmed_of: dict[int, int] = {}
    for label, f, canon, family, cuts, mirrored, trimmed in prepared:
        contact = None if native else foot_contact(canon)
        for c in cuts:
            file_keys = tuple(k + trimmed for k in c.keys)
            spike = find_spike(canon.angles[c.keys[0] : c.keys[-1] + 1], canon.fps, canon.skeleton.dof_names)
            if spike is not None:
                found.append(Rejection(trial_name(f), file_keys, spike, mirrored, keep_outliers))
                if not keep_outliers:
                    continue
            angles, rv, fraction = normalise(canon, c, key_phases, s, cyc, contact)
            trimmed_of[len(report.segments)] = trimmed
            report.segments.append(
                TrainingSegment(
                    trial_name(f),
                    subject_of(f),
                    family,
                    label,
                    c.keys,
                    angles,
                    rv,
                    (c.keys[-1] - c.keys[0]) / canon.fps,
                    mirrored,
                    fraction,
                )
            )
    if len(report.segments) >= 2:
        outliers = reconstruction_outliers(
            np.stack([g.angles for g in report.segments]),
            [g.trial for g in report.segments],
            variance,
            n_components,
        )
        for i, residual, median in outliers:
            g = report.segments[i]
            why = (
                f"reconstruction outlier: the other trials' eigen-motions reconstruct it to "
                f"{np.degrees(residual):.1f} degrees rms, {residual / median:.1f} times the median of all cycles"
            )
            keys = tuple(k + trimmed_of[i] for k in g.keys)
            found.append(Rejection(g.trial, keys, why, g.mirrored, keep_outliers))
        if not keep_outliers:
            out = {i for i, *_ in outliers}
            report.segments = [g for i, g in enumerate(report.segments) if i not in out]
    for rejection in found:
        report.rejected.append(rejection)
        warnings.warn(rejection.describe(), stacklevel=3)
    if len(report.segments) < 2:
        reasons = "; ".join(
            why if Path(where).name in why else f"{Path(where).name}: {why}" for where, why in report.skipped[:3]
        )
        more = f"; and {len(report.skipped) - 3} more" if len(report.skipped) > 3 else ""
        raise ValueError(
            f"too few {activity} motions to learn from: {len(report.segments)} found in {len(files)} trials"
            + (f" ({len(report.skipped)} skipped: {reasons}{more})" if report.skipped else "")
        )
    data = np.stack([seg.angles for seg in report.segments])
    pca = PCAMotionModel(n_components=n_components, variance=variance, cyclic=cyc).fit(data)
    offsets = np.mean([canon.skeleton.offsets for _, _, canon, *_ in prepared], axis=0)
    base = prepared[0][2].skeleton if native else canonical_skeleton()
    skel = base.replace(offsets=offsets)
    training = [
        {"trial": g.trial, "subject": g.subject, "family": g.family, "activity": g.label, "keys": list(g.keys)}
        | ({"mirrored": True} if g.mirrored else {})
        for g in report.segments
    ]
    model = MotionModel(
        pca=pca,
        activity=activity,
        skeleton=skel,
        training=training,
        key_phases=list(key_phases),
        root_velocity=np.stack([g.root_velocity for g in report.segments]),
        durations=np.array([g.duration for g in report.segments]),
        training_motions=data,
        contact=None if native else np.stack([g.contact for g in report.segments if g.contact is not None]),
    )
    report.seconds = time.perf_counter() - started
    return model, report
