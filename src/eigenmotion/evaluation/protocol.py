"""The paper's synthetic protocol (section 5.4.2): project real mocap, track it, compare.

Each sequence is projected through a virtual 640x480 camera that sees the whole sequence,
with the root at the image centre at mid-sequence; the tracker runs on those 2D joints (with
optional noise and dropped joints); errors are measured against the file's own positions of
every joint the canonical body model maps to, so retargeting error counts too.

What the tracker is given is stated by two settings, so that figures can be compared:
``skeleton`` — ``"own"`` (the subject's exact bones: the lab protocol), ``"model"`` (the
model's mean skeleton, scaled from the floor) or ``"estimated"`` (proportions estimated from
the 2D joints against a body prior that leaves the subject out, only the subject's height
given, as a user would measure it); ``camera`` — ``"full"`` (intrinsics and pose),
``"intrinsics"`` (the pose estimated from the person) or ``"guess"`` (intrinsics guessed
from the image size too). Errors are measured in the camera's coordinates (the pose of an
estimated camera about the vertical is arbitrary): the absolute 3D error, the pelvis-aligned
MPJPE and the Procrustes-aligned PA-MPJPE (per frame: rotation, translation and scale).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property, partial
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from ..batch import Task, run_tasks
from ..cameras import Camera
from ..io import load_motion
from ..kinematics import forward_with_frames
from ..models import MotionModel
from ..motion import Motion
from ..retarget import CANONICAL_JOINTS, FAMILY_MAPS, retarget, source_points
from ..shape import BodyPrior, stature
from ..shape.ground import guess_intrinsics
from ..skeleton import Skeleton
from ..tracking import JointProjectionTerm, Tracker, TrackerOptions, TrackResult
from ..tracking.pipeline import track_observations
from ..tracking.refine import BodyFit, RefineOptions, fit_global
from ..tracking.trust import OutsideModel, outside_model

REFINEMENT = RefineOptions()  # evaluate's default: the whole-sequence refinement after the window
PAPER9 = ("l_ankle", "r_ankle", "l_knee", "r_knee", "chest", "head", "l_shoulder", "l_elbow", "l_wrist")
VIEWS = {"side": 90.0, "front": 0.0, "diagonal": 45.0, "back": 180.0}
SKELETONS = ("own", "model", "estimated")
CAMERAS = ("full", "intrinsics", "guess")
CUES = ("joints", "silhouette", "flow")


@dataclass(frozen=True, eq=False)
class RenderedImages:
    """A synthetic sequence rendered through its camera (:mod:`eigenmotion.render`): the frames
    and the foreground masks background subtraction finds in them (noisy, as a user's are)."""

    images: NDArray
    masks: NDArray

    @cached_property
    def mask_data(self):
        """The masks prepared for the silhouette term, once for every camera it is seen through."""
        from ..tracking.terms.silhouette import MaskData

        return MaskData(self.masks)


def render_images(seq: SyntheticSequence, seed: int = 0) -> RenderedImages:
    """Render ``seq``'s own body (its canonical retargeting) through the protocol camera over a
    cluttered background with sensor noise, and subtract the empty background."""
    from ..body import BodyVolume
    from ..images import masks_from_background
    from ..render import RenderedFrames, Renderer, RenderOptions

    renderer = Renderer(seq.camera, BodyVolume.from_skeleton(seq.truth_canonical.skeleton), RenderOptions(seed=seed))
    frames = RenderedFrames.join(list(renderer.frames(seq.truth_canonical)))
    return RenderedImages(frames.images, masks_from_background(frames.images, renderer.background_image))


def observation_terms(
    camera: Camera, seq: SyntheticSequence, cues: tuple[str, ...], images: RenderedImages | None, skeleton: Skeleton
) -> list:
    """The terms of ``cues`` seen through ``camera``: the 2D joints, the silhouettes and the flow
    of ``images``, the latter two with the ellipsoids of ``skeleton`` (the body the tracker is
    given, or its start when the body is estimated)."""
    from ..body import BodyVolume
    from ..tracking.terms.flow import FlowTerm
    from ..tracking.terms.silhouette import SilhouetteTerm

    terms: list = projection_terms(camera, seq.keypoints, seq.joints) if "joints" in cues else []
    if "silhouette" in cues or "flow" in cues:
        assert images is not None
        volume = BodyVolume.from_skeleton(skeleton)
        if "silhouette" in cues:
            terms.append(SilhouetteTerm(camera, images.mask_data, volume))
        if "flow" in cues:
            terms.append(FlowTerm(camera, images.images, volume))
    return terms


def virtual_camera(
    points: NDArray,
    view: str | float = "side",
    width: int = 640,
    height: int = 480,
    focal: float = 600.0,
    margin: float = 0.05,
    elevation: float = 0.0,
) -> Camera:
    """A camera whose image holds every point of the sequence, the root centred at mid-sequence.

    ``view`` is the angle (degrees) between the viewing direction and the direction of travel:
    ``"side"`` (90), ``"front"`` (0, facing the subject), ``"diagonal"`` (45), ``"back"``.
    ``elevation`` (degrees) raises the camera to look down at the root by that angle (0: level,
    at the root's height).
    """
    angle = np.deg2rad(VIEWS[view] if isinstance(view, str) else float(view))
    root = points[:, 0]
    mid = root[len(root) // 2]
    travel = root[-1] - root[0]
    travel[1] = 0.0
    if np.linalg.norm(travel) < 0.2:  # standing still: face the body
        hips = (
            points[len(root) // 2, CANONICAL_JOINTS.index("l_hip")]
            - points[len(root) // 2, CANONICAL_JOINTS.index("r_hip")]
        )
        travel = np.cross(hips, [0.0, 1.0, 0.0])
        travel[1] = 0.0
    d = travel / np.linalg.norm(travel)
    up = np.array([0.0, 1.0, 0.0])
    # viewing direction: rotate "towards the subject from the front" (-d) by the view angle about up
    view_dir = Rotation.from_rotvec(up * angle).apply(-d)
    if elevation:  # tilt the viewing direction downwards about the horizontal axis across it
        across = np.cross(view_dir, up)
        view_dir = Rotation.from_rotvec(-across / np.linalg.norm(across) * np.deg2rad(elevation)).apply(view_dir)
    lo, hi = 0.5, 200.0
    for _ in range(60):
        dist = 0.5 * (lo + hi)
        cam = Camera.look_at(mid - view_dir * dist, mid, focal, width, height)
        uv = cam.project(points.reshape(-1, 3))
        z = cam.to_camera(points.reshape(-1, 3))[:, 2]
        inside = (
            np.all(z > 0.1)
            and uv[:, 0].min() >= margin * width
            and uv[:, 0].max() <= (1 - margin) * width
            and uv[:, 1].min() >= margin * height
            and uv[:, 1].max() <= (1 - margin) * height
        )
        lo, hi = (lo, dist) if inside else (dist, hi)
    return Camera.look_at(mid - view_dir * hi, mid, focal, width, height)


@dataclass
class SequenceResult:
    """One tracked sequence's errors: 2D (px), absolute 3D, pelvis-aligned (MPJPE) and
    Procrustes-aligned (PA-MPJPE) 3D (mm), joint angle (rad); ``inputs`` says what the
    tracker was given (skeleton, camera) and what it estimated; ``camera`` is the camera the
    result is expressed with (estimated or given), ``camera_true`` the protocol's."""

    path: str
    frames: int
    fps: float
    mean_2d_px: float
    mean_3d_mm: float
    mean_angle_rad: float
    seconds: float
    reinitialised: list[int] = field(default_factory=list)
    outside_model_fraction: float | None = None  # frames the model does not describe (tracking.trust); None: not judged
    arrays: dict = field(default_factory=dict, repr=False)
    mpjpe_mm: float = float("nan")
    pa_mpjpe_mm: float = float("nan")
    inputs: dict = field(default_factory=dict)
    camera: Camera = field(kw_only=True, repr=False)
    camera_true: Camera = field(kw_only=True, repr=False)

    def summary(self) -> dict:
        return {
            k: getattr(self, k)
            for k in (
                "path",
                "frames",
                "fps",
                "mean_2d_px",
                "mean_3d_mm",
                "mpjpe_mm",
                "pa_mpjpe_mm",
                "mean_angle_rad",
                "seconds",
                "reinitialised",
                "outside_model_fraction",
                "inputs",
            )
        }


def procrustes_aligned(pred: NDArray, truth: NDArray) -> NDArray:
    """``pred`` (T, J, 3) aligned frame by frame to ``truth`` by the similarity (rotation,
    translation, scale) that minimises the squared distances."""
    mp, mt = pred.mean(1, keepdims=True), truth.mean(1, keepdims=True)
    a, b = pred - mp, truth - mt
    u, sv, vt = np.linalg.svd(np.swapaxes(a, 1, 2) @ b)
    d = np.sign(np.linalg.det(u @ vt))
    sv = sv.copy()
    sv[:, -1] *= d
    u = u.copy()
    u[:, :, -1] *= d[:, None]
    rot = u @ vt
    scale = sv.sum(1) / np.maximum((a**2).sum((1, 2)), 1e-12)
    return scale[:, None, None] * (a @ rot) + mt


def position_errors(pred: NDArray, truth: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """Per frame and joint (m): absolute, pelvis-aligned and Procrustes-aligned distances."""
    e_abs = np.linalg.norm(pred - truth, axis=-1)
    e_rel = np.linalg.norm((pred - pred[:, :1]) - (truth - truth[:, :1]), axis=-1)
    e_pa = np.linalg.norm(procrustes_aligned(pred, truth) - truth, axis=-1)
    return e_abs, e_rel, e_pa


def local_rotations(skel, g: NDArray, angles: NDArray) -> NDArray:
    """Each joint's rotation relative to its parent (root: world), (T, J, 3, 3)."""
    _, glob = forward_with_frames(skel, g[:, :3], g[:, 3:], angles)
    loc = glob.copy()
    for j in range(1, skel.n_joints):
        loc[:, j] = np.swapaxes(glob[:, skel.parents[j]], -1, -2) @ glob[:, j]
    return loc


def joint_angle_error(skel, truth_g, truth_angles, g, angles) -> NDArray:
    """Geodesic angle (rad) between true and tracked local rotations of the joints with dofs, (T, J')."""
    a = local_rotations(skel, truth_g, truth_angles)
    b = local_rotations(skel, g, angles)
    rel = np.swapaxes(a, -1, -2) @ b
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1)
    moving = [j for j in range(1, skel.n_joints) if skel.joint_axes[j]]
    return np.arccos(cos)[:, moving]


@dataclass
class SyntheticSequence:
    """A mocap sequence seen by a virtual camera: the tracker's input and the ground truth."""

    path: str
    family: str
    fps: float
    truth: NDArray  # (T, 19, 3) the file's own positions of the canonical joints
    truth_canonical: Motion  # retargeted: the sequence's own skeleton and joint angles
    camera: Camera
    keypoints: NDArray  # (T, K, 2) observed, NaN = dropped
    joints: NDArray  # (K,) canonical joint of each keypoint

    @property
    def n_frames(self) -> int:
        return len(self.truth)

    def term(self) -> JointProjectionTerm:
        return JointProjectionTerm(self.camera, self.keypoints, self.joints)


def synthetic_sequence(
    path: str | Path | Motion,
    joints: str = "all",
    noise_px: float = 0.0,
    drop: float = 0.0,
    seed: int = 0,
    view: str = "side",
    every: int = 1,
    elevation: float = 0.0,
    drop_runs: float = 0.0,
) -> SyntheticSequence:
    """Project a mocap file (or a loaded Motion) through the protocol's virtual camera, with
    optional noise and drops: a fraction ``drop`` of the joints' observations, at random, or
    with ``drop_runs`` (seconds) hidden in runs of that length, as occlusions hide them."""
    motion = (path if isinstance(path, Motion) else load_motion(path)).without_leading_rest_frame()[::every]
    path = (motion.source or "motion") if isinstance(path, Motion) else path
    fam, truth = source_points(motion)
    truth_canon = retarget(motion, exact=True).motion  # the subject's own body, as exact as it gets
    cam = virtual_camera(truth, view, elevation=elevation)
    if joints == "all":
        sel = np.arange(len(CANONICAL_JOINTS))
    elif joints == "paper9":
        sel = np.array([CANONICAL_JOINTS.index(j) for j in PAPER9])
    else:
        raise ValueError(f"joints must be 'all' or 'paper9', got {joints!r}")
    rng = np.random.default_rng(seed)
    kp = cam.project(truth[:, sel]) + rng.normal(size=(len(truth), len(sel), 2)) * noise_px
    if drop > 0 and drop_runs > 0:
        kp[hidden_runs(rng, kp.shape[:2], drop, max(1, round(drop_runs * motion.fps)))] = np.nan
    elif drop > 0:
        kp[rng.random(kp.shape[:2]) < drop] = np.nan
    return SyntheticSequence(str(path), fam, motion.fps, truth, truth_canon, cam, kp, sel)


def hidden_runs(rng: np.random.Generator, shape: tuple[int, int], fraction: float, length: int) -> NDArray:
    """(T, K) bool: for each joint, runs of ``length`` frames hidden at random starts until about
    ``fraction`` of its frames are hidden."""
    n, k = shape
    out = np.zeros(shape, bool)
    target = round(fraction * n)
    for j in range(k):
        for _ in range(10 * (n // max(length, 1) + 1)):
            if out[:, j].sum() >= target:
                break
            start = int(rng.integers(0, max(n - length, 0) + 1))
            out[start : start + length, j] = True
    return out


def score(
    seq: SyntheticSequence,
    result: TrackResult,
    seconds: float,
    camera: Camera | None = None,
    inputs: dict | None = None,
    outside: OutsideModel | None = None,
) -> SequenceResult:
    """The protocol's errors of a tracked sequence; ``camera`` is the one the result is
    expressed with (default: the protocol's), compared in the cameras' own coordinates; and,
    given, which frames are outside the model."""
    cam, truth, truth_canon = seq.camera, seq.truth, seq.truth_canonical
    used = cam if camera is None else camera
    skel = result.skeleton
    e2d = np.linalg.norm(used.project(result.joints3d) - cam.project(truth), axis=-1)
    e_abs, e_rel, e_pa = position_errors(used.to_camera(result.joints3d), cam.to_camera(truth))
    g_true = np.concatenate([truth_canon.root_position, truth_canon.root_rotation], axis=1)
    eang = joint_angle_error(skel, g_true, truth_canon.angles, result.g, result.angles)
    names = [FAMILY_MAPS[seq.family][c] for c in CANONICAL_JOINTS]
    arrays = {
        "joint_names": np.array(names),
        "joints3d": result.joints3d,
        "joints3d_true": truth,
        "alpha": result.alpha,
        "mu": result.mu,
        "g": result.g,
    }
    if outside is not None:
        arrays["outside_model"] = outside.outside_model
        arrays.update({f"trust_{k}": v for k, v in outside.scores.items()})
    return SequenceResult(
        seq.path,
        seq.n_frames,
        seq.fps,
        float(e2d.mean()),
        float(e_abs.mean() * 1000),
        float(eang.mean()),
        seconds,
        list(result.reinitialised),
        outside.outside_model_fraction if outside is not None else None,
        arrays,
        float(e_rel.mean() * 1000),
        float(e_pa.mean() * 1000),
        dict(inputs or {}),
        camera=used,
        camera_true=cam,
    )


def evaluate_sequence(
    model: MotionModel,
    path: str | Path | Motion,
    options: TrackerOptions | None = None,
    joints: str = "all",
    noise_px: float = 0.0,
    drop: float = 0.0,
    seed: int = 0,
    view: str = "side",
    skeleton: str = "own",
    every: int = 1,
    global_style: bool = False,
    refinement: RefineOptions | None = REFINEMENT,
    camera: str = "full",
    focal_scale: float = 1.0,
    elevation: float = 0.0,
    body_prior: BodyPrior | None = None,
    progress: Callable[[str], Callable[[int, int], None]] | None = None,
    cues: tuple[str, ...] = ("joints",),
    drop_runs: float = 0.0,
) -> tuple[SequenceResult, TrackResult]:
    """Track one mocap sequence from its virtual 2D projections and measure the errors.

    ``cues`` are what the tracker sees: ``"joints"`` (the 2D joints of ``joints``, with
    ``noise_px`` and ``drop``), ``"silhouette"`` and ``"flow"`` (the sequence rendered through
    the protocol camera, :func:`render_images`; masks by background subtraction).
    ``drop_runs`` (seconds) hides the dropped joints in runs of that length.

    ``skeleton``: ``"own"`` tracks with the sequence's own bone lengths; ``"model"`` with the
    model's mean skeleton scaled from the floor; ``"estimated"`` estimates the proportions
    from the 2D joints (against ``body_prior``, by default the bundled subjects' without this
    sequence's subject), given the subject's height (:func:`eigenmotion.shape.stature` of its
    own skeleton). ``camera``: ``"full"``, ``"intrinsics"`` (the pose estimated) or ``"guess"``
    (intrinsics from the image size, the pose estimated); ``focal_scale`` multiplies the focal
    length the tracker is given (a wrong focal length). After the sliding window, the whole
    sequence is refined (:func:`refine`) unless ``refinement`` is None (the online tracker
    alone); ``global_style`` refines with one style instead. ``progress(stage)`` ("tracking",
    "refining") gives a ``report(done, total)`` callback per stage.
    """
    if skeleton not in SKELETONS:
        raise ValueError(f"skeleton must be one of {', '.join(SKELETONS)}, got {skeleton!r}")
    if camera not in CAMERAS:
        raise ValueError(f"camera must be one of {', '.join(CAMERAS)}, got {camera!r}")
    if not np.isfinite(focal_scale) or focal_scale <= 0:
        raise ValueError(f"focal_scale must be positive, got {focal_scale}")
    if global_style and (skeleton == "estimated" or camera != "full" or focal_scale != 1.0):
        raise ValueError("the global one-style fit runs with the own or model skeleton and the full camera")
    cues = tuple(cues)
    if not cues or any(c not in CUES for c in cues):
        raise ValueError(f"cues must be some of {', '.join(CUES)}, got {', '.join(cues) or 'none'}")
    seq = synthetic_sequence(path, joints, noise_px, drop, seed, view, every, elevation, drop_runs)
    images = render_images(seq, seed) if set(cues) - {"joints"} else None  # before the clock: not tracking
    own = seq.truth_canonical.skeleton
    opts = options or TrackerOptions()
    inputs = {"skeleton": skeleton, "camera": camera, "height_m": round(stature(own), 4), "cues": list(cues)}
    if focal_scale != 1.0:
        inputs["focal_scale"] = focal_scale
    if skeleton == "estimated" and body_prior is None:  # built before the clock starts: it is not tracking
        body_prior = held_out_prior(path)
    started = time.perf_counter()
    cam, skel_given, body = protocol_inputs(model, seq, path, skeleton, camera, focal_scale, opts, body_prior)
    start_body = (
        skel_given if skel_given is not None else (body.prior.skeleton(body.stature) if body else model.skeleton)
    )
    make_terms = partial(observation_terms, seq=seq, cues=cues, images=images, skeleton=start_body)
    terms = make_terms(cam)
    if global_style:
        tracker = Tracker(model, skel_given, opts)
        tracked = tracker.track(terms, seq.n_frames, seq.fps, progress=progress("tracking") if progress else None)
        result = fit_global(tracker, terms, tracked)
        judged = outside_model(tracker, terms, result, refinement=refinement)
        return score(seq, result, time.perf_counter() - started, inputs=inputs, outside=judged), result
    out = track_observations(
        model,
        make_terms,
        seq.n_frames,
        seq.fps,
        cam,
        estimate_pose=camera != "full",
        skeleton=skel_given,
        body=body,
        options=opts,
        refinement=refinement,
        progress=progress,
    )
    if out.notes:
        inputs["notes"] = out.notes
    seconds = time.perf_counter() - started
    terms = make_terms(out.camera)
    judged = outside_model(Tracker(model, out.result.skeleton, opts), terms, out.result, refinement=refinement)
    return score(seq, out.result, seconds, out.camera, inputs, judged), out.result


def evaluate_file(model: MotionModel, path: str | Path, **options) -> SequenceResult:
    """:func:`evaluate_sequence` of one file, its errors only (a batch task's result)."""
    return evaluate_sequence(model, path, **options)[0]


def evaluate_sequences(
    model: MotionModel,
    paths: Sequence[str | Path],
    *,
    workers: int = 1,
    scheduler: object | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    stage_progress: Callable[[Path], Callable[[str], Callable[[int, int], None]]] | None = None,
    **options,
) -> list:
    """:func:`evaluate_sequence` of every file as an independent task (:mod:`eigenmotion.batch`):
    in this process, on ``workers`` local processes or on a Dask ``scheduler``. Returns, in the
    order of ``paths``, each file's :class:`SequenceResult` or the
    :class:`~eigenmotion.batch.TaskFailure` naming it; the same numbers however it is run.
    ``progress(done, total, name)`` per file; ``stage_progress(path)`` gives the per-stage
    progress of :func:`evaluate_sequence`, in this process only."""
    local = workers == 1 and scheduler is None
    tasks = [
        Task(
            Path(p).name,
            evaluate_file,
            (model, p),
            {**options, "progress": stage_progress(Path(p))} if local and stage_progress else options,
        )
        for p in paths
    ]
    return run_tasks(tasks, workers, scheduler, progress)


def projection_terms(camera: Camera, keypoints: NDArray, joints: NDArray) -> list[JointProjectionTerm]:
    """The protocol's one observation term, 2D joints seen through ``camera``."""
    return [JointProjectionTerm(camera, keypoints, joints)]


def protocol_inputs(
    model: MotionModel,
    seq: SyntheticSequence,
    path: str | Path | Motion,
    skeleton: str,
    camera: str,
    focal_scale: float,
    options: TrackerOptions,
    body_prior: BodyPrior | None = None,
) -> tuple[Camera, Skeleton | None, BodyFit | None]:
    """What the protocol hands the tracker (see :func:`evaluate_sequence`): the camera (with
    ``camera="full"`` the protocol's, else its intrinsics, or guessed ones, times
    ``focal_scale``, marked unposed), and either a skeleton or a body to estimate at the
    subject's height against ``body_prior`` (default: the bundled prior without the subject)."""
    given = seq.camera
    k = given.K.copy() if camera != "guess" else guess_intrinsics(given.width, given.height)
    k[0, 0] *= focal_scale
    k[1, 1] *= focal_scale
    cam = Camera(k, given.R_cam_world, given.t_cam_world, given.width, given.height, given.dist, posed=camera == "full")
    own = seq.truth_canonical.skeleton
    if skeleton == "own":
        return cam, own, None
    if skeleton == "model":
        return cam, scaled_skeleton(model, seq, options), None
    return cam, None, BodyFit(body_prior or held_out_prior(path), stature(own))


def held_out_prior(path: str | Path | Motion) -> BodyPrior:
    """The bundled body prior without the subject of ``path`` (CMU naming), so that the
    subject's own body is unknown to the tracker."""
    from ..models.training import subject_of

    return BodyPrior.bundled(exclude_subjects={subject_of(path if isinstance(path, Motion) else Path(path))})


TOE_CLEARANCE_M = 0.03  # height of the canonical toe point (ball of the foot) when it is on the floor


def scaled_skeleton(
    model: MotionModel, seq: SyntheticSequence, options: TrackerOptions | None = None, seconds: float = 1.5
) -> Skeleton:
    """The model's mean skeleton with a scale estimated from the 2D joints and the floor.

    From 2D alone the scale is not observable: scaling the body and its distance about the
    camera centre leaves every projection unchanged. What fixes it is the floor (y = 0 in the
    camera's world frame): the first ``seconds`` are tracked with the mean skeleton, and the
    scale about the camera centre that puts the lower toe of each frame on the floor (median
    over frames) is the estimate, clipped to [0.7, 1.3].
    """
    n = max(3, min(seq.n_frames, round(seconds * seq.fps)))
    part = replace(seq, keypoints=seq.keypoints[:n])
    res = Tracker(model, model.skeleton, options or TrackerOptions()).track([part.term()], n, seq.fps)
    toes = [CANONICAL_JOINTS.index(j) for j in ("l_toe", "r_toe")]
    lowest = float(np.median(res.joints3d[:, toes, 1].min(axis=1)))
    cy = float(seq.camera.center_world[1])
    scale = (TOE_CLEARANCE_M - cy) / (lowest - cy) if abs(lowest - cy) > 1e-6 else 1.0
    return model.skeleton.scaled(float(np.clip(scale, 0.7, 1.3)))


def aggregate(results: list[SequenceResult]) -> dict:
    """Frame-weighted means over sequences, and the per-sequence summaries."""
    frames = np.array([r.frames for r in results], float)

    def wmean(key: str) -> float:
        return float(np.sum([getattr(r, key) * n for r, n in zip(results, frames, strict=True)]) / frames.sum())

    total_s = float(sum(r.seconds for r in results))
    judged = all(r.outside_model_fraction is not None for r in results)
    return {
        "mean_2d_px": wmean("mean_2d_px"),
        "mean_3d_mm": wmean("mean_3d_mm"),
        "mpjpe_mm": wmean("mpjpe_mm"),
        "pa_mpjpe_mm": wmean("pa_mpjpe_mm"),
        "mean_angle_rad": wmean("mean_angle_rad"),
        "outside_model_fraction": wmean("outside_model_fraction") if judged else None,
        "frames": int(frames.sum()),
        "tracking_fps": float(frames.sum() / total_s) if total_s > 0 else 0.0,  # frames tracked per second
        "sequences": [r.summary() for r in results],
    }
