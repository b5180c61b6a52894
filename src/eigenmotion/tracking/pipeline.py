"""The path a user takes: observations, a camera that may be rough, a body nobody measured.

:func:`track_observations` runs the sliding window and the whole-sequence refinement with
what the user has, and says what it had to estimate:

- the body: the skeleton given (the lab protocol's own bones), or proportions estimated from
  the observations against a :class:`~eigenmotion.shape.BodyPrior` (:class:`BodyFit`), at the
  person's height when known;
- the camera's pose: given, or estimated from the upright, floor-bound person when only the
  intrinsics are known (:mod:`eigenmotion.shape.ground`): a first pass from a level camera,
  then the sequence is tracked again from the estimated pose;
- two passes whenever something is estimated: the second starts from the first's body (and
  camera), so that the sliding window tracks with proportions near the person's; a sequence
  faster than ``ESTIMATION_FPS`` has them on every k-th frame, then every frame is tracked
  with the body and camera so found;
- the scale: from the person's height; else from the camera's height above the floor (a full
  camera, or a height the user gives), through the floor the tracked feet stand on; else the
  result is up to scale (the body at the prior's mean stature).

:func:`track_calibrated` is the same path for observations that fix the scale themselves
(several calibrated cameras): nothing about the cameras is estimated, and the person's
height is estimated with the proportions when it is not given.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ..cameras import Camera
from ..models import MotionModel
from ..shape import MAX_STATURE_M, MIN_STATURE_M, at_stature, stature
from ..shape.ground import camera_from_ground, ground_from_body, level_camera
from ..skeleton import Skeleton
from .options import TrackerOptions
from .protocol import SeenByCameras
from .refine import BodyFit, RefineOptions, refine
from .window import Tracker, TrackResult

DEFAULT_OPTIONS = TrackerOptions()
DEFAULT_REFINEMENT = RefineOptions()


@dataclass
class TrackedSequence:
    """A tracked sequence and how it was obtained.

    Attributes
    ----------
    result : TrackResult (its ``skeleton`` is the body used, estimated or given)
    camera : the camera the result is expressed with (estimated pose when ``camera_estimated``)
    camera_estimated : the camera's pose (pitch, roll, height) came from the person
    body_estimated : the proportions came from the observations
    up_to_scale : neither the person's nor the camera's height was known
    stature : the body's standing height (m)
    notes : what was estimated, in words, for the user
    """

    result: TrackResult
    camera: Camera
    camera_estimated: bool = False
    body_estimated: bool = False
    up_to_scale: bool = False
    stature: float = 0.0
    notes: list[str] = field(default_factory=list)


def _track(
    model, skel, terms, n_frames, fps, options, refinement, body, progress, label="", activity=None
) -> TrackResult:
    tracker = Tracker(model, skel, options)
    result = tracker.track(
        terms, n_frames, fps, progress=progress("tracking" + label) if progress else None, activity=activity
    )
    if refinement is not None:
        result = refine(
            tracker, terms, result, refinement, body, progress=progress("refining" + label) if progress else None
        )
    return result


ESTIMATION_FPS = 30.0  # the rate the body and the camera are estimated at
MIN_ESTIMATION_FRAMES = 60


def estimation_step(fps: float, n_frames: int) -> int:
    """Every how many frames a sequence is tracked while its body and camera are estimated:
    frames at about ``ESTIMATION_FPS`` (at least ``MIN_ESTIMATION_FRAMES`` of them)."""
    step = max(1, round(fps / ESTIMATION_FPS))
    while step > 1 and -(-n_frames // step) < MIN_ESTIMATION_FRAMES:
        step -= 1
    return step


def _estimate_then_track(
    model, make_terms, n_frames, fps, camera, step, *, estimate_pose, body, camera_height, options, refinement, progress
) -> TrackedSequence:
    """A fast sequence: the body and the camera estimated on every ``step``-th frame (both
    passes), then every frame tracked and refined with them held. At the rate the tracker's
    and the refinement's weights were chosen at, the estimate does not bend the body to fit
    what the model gets wrong in a stretch of frames (a standing start); held-out 10_04 at
    120 fps, body estimated, full camera: 78 mm estimated on every frame, 16 mm this way."""
    every = np.arange(0, n_frames, step)
    part = track_observations(
        model,
        lambda cam: [term.subset(every) for term in make_terms(cam)],
        len(every),
        fps / step,
        camera,
        estimate_pose=estimate_pose,
        body=body,
        camera_height=camera_height,
        options=options,
        refinement=refinement,
        progress=progress and (lambda stage: progress(stage + f" (every {step}th frame)")),
    )
    result = _track(
        model, part.result.skeleton, make_terms(part.camera), n_frames, fps, options, refinement, None, progress
    )
    notes = [
        *part.notes,
        f"estimated on every {step}th frame ({fps / step:.0f} fps), then every frame tracked with them",
    ]
    return replace(part, result=result, notes=notes)


def _camera_height(result: TrackResult, camera: Camera) -> float:
    """The camera's height above the floor the tracked feet stand on."""
    joints_cam = camera.to_camera(result.joints3d)
    _, height = ground_from_body(joints_cam)
    return height


def track_observations(
    model: MotionModel,
    make_terms: Callable[[Camera], Sequence],
    n_frames: int,
    fps: float,
    camera: Camera,
    *,
    estimate_pose: bool = False,
    skeleton: Skeleton | None = None,
    body: BodyFit | None = None,
    camera_height: float | None = None,
    options: TrackerOptions = DEFAULT_OPTIONS,
    refinement: RefineOptions | None = DEFAULT_REFINEMENT,
    progress: Callable[[str], Callable[[int, int], None]] | None = None,
) -> TrackedSequence:
    """Track ``n_frames`` of observations (``make_terms(camera)`` builds the terms seen through
    a camera) with what is known; see the module notes.

    ``skeleton`` fixes the body; otherwise ``body`` estimates it (needs ``refinement``), and
    with neither the model's mean skeleton is used. ``estimate_pose`` ignores the camera's
    pose (only its intrinsics are used). ``camera_height`` (m) is the camera's known height
    above the floor. ``progress(stage)`` gives a ``report(done, total)`` callback per stage.
    """
    if body is not None and refinement is None:
        raise ValueError("estimating the body needs the whole-sequence refinement")
    estimating_body = skeleton is None and body is not None
    step = estimation_step(fps, n_frames) if (estimate_pose or estimating_body) else 1
    if step > 1:
        return _estimate_then_track(
            model,
            make_terms,
            n_frames,
            fps,
            camera,
            step,
            estimate_pose=estimate_pose,
            body=body,
            camera_height=camera_height,
            options=options,
            refinement=refinement,
            progress=progress,
        )
    notes: list[str] = []
    known_floor = not estimate_pose or camera_height is not None
    scale_from_floor = estimating_body and body is not None and body.height is None and known_floor
    if skeleton is None:
        skeleton = body.prior.skeleton(body.stature) if body is not None else model.skeleton
    cam = level_camera(camera) if estimate_pose else camera
    passes = 2 if (estimate_pose or estimating_body) else 1
    result: TrackResult | None = None
    for k in range(passes):
        last = k == passes - 1
        label = "" if last else " (first pass)"
        # the legs' activity is read off the observations once, in the first pass
        result = _track(
            model,
            skeleton,
            make_terms(cam),
            n_frames,
            fps,
            options,
            refinement,
            body if estimating_body else None,
            progress,
            label,
            None if result is None else result.activity,
        )
        if last:
            break
        scale = 1.0
        if estimate_pose:
            up, h_cam = ground_from_body(cam.to_camera(result.joints3d))
            if camera_height is not None:
                scale = camera_height / h_cam
                h_cam = camera_height
            cam = camera_from_ground(camera, up, h_cam)
        elif scale_from_floor:
            scale = (cam.center_world[1] if camera_height is None else camera_height) / _camera_height(result, cam)
        if estimating_body and body is not None:
            # the next pass starts from this pass's body (at the height the floor gave, if it did):
            # the window tracks better with proportions near the person's than with the prior's mean
            if scale_from_floor:
                body = replace(body, height=float(np.clip(stature(result.skeleton) * scale, 0.8, 2.4)))
            skeleton = at_stature(result.skeleton, body.stature)
    assert result is not None
    if estimate_pose:
        tilt = np.degrees(np.arcsin(np.clip(cam.R_cam_world[2, 1], -1, 1)))
        roll = np.degrees(np.arctan2(-cam.R_cam_world[0, 1], cam.R_cam_world[1, 1] * -1))
        notes.append(
            f"camera pose estimated from the person: {cam.center_world[1]:.2f} m above the floor, "
            f"looking {abs(tilt):.1f} deg {'down' if tilt < 0 else 'up'}, rolled {roll:+.1f} deg"
        )
    up_to_scale = estimating_body and body is not None and body.height is None and not scale_from_floor
    if estimating_body:
        how = (
            "up to scale (no height given)"
            if up_to_scale
            else f"at a height of {stature(result.skeleton):.2f} m" + (" (from the floor)" if scale_from_floor else "")
        )
        notes.append(f"body proportions estimated from the observations, {how}")
    return TrackedSequence(result, cam, estimate_pose, estimating_body, up_to_scale, stature(result.skeleton), notes)


FREE_STATURE_SD_M = 0.05  # how loosely an unknown stature keeps to its starting value when the cameras fix the scale


def track_calibrated(
    model: MotionModel,
    terms: Sequence,
    n_frames: int,
    fps: float,
    *,
    skeleton: Skeleton | None = None,
    body: BodyFit | None = None,
    options: TrackerOptions = DEFAULT_OPTIONS,
    refinement: RefineOptions | None = DEFAULT_REFINEMENT,
    progress: Callable[[str], Callable[[int, int], None]] | None = None,
) -> TrackedSequence:
    """Track ``n_frames`` of observations that fix the scale themselves: several calibrated
    cameras (:class:`~eigenmotion.tracking.terms.MultiViewJointTerm`), whose poses are known.

    ``skeleton`` fixes the body. Otherwise ``body`` estimates its proportions (needs
    ``refinement``): at ``body.height`` when given; without it the stature is estimated as
    well, since the cameras see the person's size — the first pass starts at the prior's mean
    stature and holds it only loosely (``FREE_STATURE_SD_M``), the second starts from the first
    pass's body and stature. With neither, the model's mean skeleton is used (one pass).
    """
    cameras = [cam for term in terms if isinstance(term, SeenByCameras) for cam in term.cameras]
    if not cameras:
        raise ValueError("tracking with calibrated cameras needs a term seen by cameras")
    result, notes = track_metric(
        model,
        terms,
        n_frames,
        fps,
        skeleton=skeleton,
        body=body,
        options=options,
        refinement=refinement,
        progress=progress,
        scale_from="the cameras",
    )
    estimated = skeleton is None and body is not None
    return TrackedSequence(result, cameras[0], body_estimated=estimated, stature=stature(result.skeleton), notes=notes)


def track_metric(
    model: MotionModel,
    terms: Sequence,
    n_frames: int,
    fps: float,
    *,
    skeleton: Skeleton | None = None,
    body: BodyFit | None = None,
    options: TrackerOptions = DEFAULT_OPTIONS,
    refinement: RefineOptions | None = DEFAULT_REFINEMENT,
    progress: Callable[[str], Callable[[int, int], None]] | None = None,
    scale_from: str = "the observations",
) -> tuple[TrackResult, list[str]]:
    """:func:`track_calibrated` for any observations in metres (calibrated cameras, 3D points,
    point clouds): the tracked sequence and what was estimated, in words (the stature, when
    not given, "from" ``scale_from``)."""
    if body is not None and refinement is None:
        raise ValueError("estimating the body needs the whole-sequence refinement")
    if skeleton is not None or body is None:
        skel = skeleton or model.skeleton
        return _track(model, skel, terms, n_frames, fps, options, refinement, None, progress), []
    known = body.height is not None
    fit = body if known else replace(body, height=body.stature, sd_height=FREE_STATURE_SD_M)
    first = _track(
        model,
        fit.prior.skeleton(fit.stature),
        terms,
        n_frames,
        fps,
        options,
        refinement,
        fit,
        progress,
        " (first pass)",
    )
    if not known:
        fit = replace(fit, height=float(np.clip(stature(first.skeleton), MIN_STATURE_M, MAX_STATURE_M)))
    result = _track(
        model, first.skeleton, terms, n_frames, fps, options, refinement, fit, progress, activity=first.activity
    )
    how = "at the height given" if known else f"its height too, from {scale_from}"
    return result, [f"body proportions estimated from the observations, {how}: {stature(result.skeleton):.2f} m"]
