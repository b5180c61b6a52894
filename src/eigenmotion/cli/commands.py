"""Sub-commands. Each ``register_*`` adds one parser whose ``run`` does the work."""

from __future__ import annotations

import json
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from .. import data
from ..batch import TaskFailure, failures
from ..cameras import Camera
from ..errors import MotionFileError
from ..evaluation import SequenceResult, aggregate, evaluate_sequence, evaluate_sequences
from ..io import find_motion_files, load_motion, read_camera, write_bvh
from ..models import MotionModel
from ..pipelines import learn
from ..recognition import StyleClassifier, segment_labels
from ..tracking import RefineOptions, TrackerOptions, outside_model
from . import checks
from .checks import UsageError
from .detect import keypoints_for_track, register_detect
from .outputs import Outputs, describe
from .progress import bar as _progress
from .render import register_render
from .track_images import read_masks

OUTSIDE_WARNING = 0.2  # track warns when more than this fraction of the frames is outside the model


def motion_summary(path: Path) -> dict:
    m = load_motion(path)
    pos = m.positions()
    lo, hi = pos.reshape(-1, 3).min(0), pos.reshape(-1, 3).max(0)
    return {
        "path": str(path),
        "family": m.skeleton.family,
        "joints": m.joint_names,
        "n_joints": len(m.joint_names),
        "dof": m.skeleton.n_dofs + 6,
        "frames": len(m),
        "fps": m.fps,
        "duration_s": round(m.duration, 6),
        "extent_m": {"min": lo.round(4).tolist(), "max": hi.round(4).tolist(), "size": (hi - lo).round(4).tolist()},
    }


def _motion_files(paths: list[str], what: str = "PATH") -> list[Path]:
    """The motion files among ``paths`` (folders searched); an error when there are none."""
    files = find_motion_files(paths)
    if not files:
        raise UsageError(f"{what}: no motion files (.bvh, .amc, optionally .gz) in {', '.join(paths)}")
    return files


def _info(args) -> int:
    files = _motion_files(args.paths)
    summaries = [motion_summary(f) for f in files]
    if args.json:
        print(json.dumps(summaries if len(summaries) != 1 else summaries[0], indent=2))
        return 0
    for s in summaries:
        size = np.array(s["extent_m"]["size"])
        print(f"{s['path']}")
        print(f"  family   {s['family']}")
        print(f"  joints   {s['n_joints']}: {' '.join(s['joints'])}")
        print(f"  dof      {s['dof']} (6 root + {s['dof'] - 6} joint angles)")
        print(f"  frames   {s['frames']} at {s['fps']:g} fps = {s['duration_s']:.2f} s")
        print(f"  extent   {size[0]:.2f} x {size[1]:.2f} x {size[2]:.2f} m (x, y, z)")
    return 0


def register_info(sub) -> None:
    p = sub.add_parser("info", help="what a motion file (or folder of them) holds")
    p.add_argument("paths", nargs="+", help="BVH / AMC files or folders")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=_info)


def _sources(items: list[str], activity: str) -> list:
    """PATH or LABEL=PATH; no paths: the bundled trials of the activity (or of each part of a+b)."""
    parts = activity.split("+")
    if not items:
        out: list = []
        extra = data.subject35_walks_and_jogs()
        for part in parts:
            trials = data.select(part)
            more = [(lab, m) for lab, m in extra if lab == part]
            if not trials and not more:
                raise UsageError(f"--activity: no bundled trials of activity {part!r}; give PATHS")
            out.extend([(part, t.path) for t in trials] + more)
        return out
    out = [tuple(i.split("=", 1)) if "=" in i and not Path(i).exists() else i for i in items]
    for item in out:
        if isinstance(item, tuple) and item[0] not in parts:
            raise UsageError(f"{item[0]}={item[1]}: label {item[0]!r} is not a part of --activity {activity}")
        path = item[1] if isinstance(item, tuple) else item
        if not Path(path).exists():
            raise UsageError(f"{path}: no such file or folder")
        if Path(path).is_dir():
            _motion_files([path], "PATHS")
    return out


def _read_keys(path: str | None) -> dict | None:
    if path is None:
        return None
    from ..errors import MotionFileError

    try:
        keys = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise MotionFileError(f"cannot read key frames ({getattr(exc, 'strerror', None) or exc})", path) from exc
    except json.JSONDecodeError as exc:
        raise MotionFileError(f"key frames: not JSON: {exc.msg}", path, exc.lineno) from exc
    if not isinstance(keys, dict) or not all(isinstance(v, list) for v in keys.values()):
        raise MotionFileError('key frames must be {"trial": [[frame, ...], ...], ...}', path)
    return keys


def _learn(args) -> int:
    keys = _read_keys(args.keys)
    sources = _sources(args.paths, args.activity)
    with Outputs(inputs=[args.keys, *args.paths]) as out:
        target = out.file(args.output, "-o/--output")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                model, rep = learn(
                    sources,
                    args.activity,
                    n_samples=args.samples,
                    variance=args.variance,
                    n_components=args.components,
                    progress=_progress("learning"),
                    key_frames=keys,
                    native=args.native,
                    mirror=args.mirror,
                    keep_outliers=args.keep_outliers,
                    workers=args.workers,
                    scheduler=args.scheduler,
                )
            except ValueError as exc:
                if args.components and "n_components" in str(exc):  # known only once the motions are cut
                    raise UsageError(f"--components {args.components}: too many for these motions ({exc})") from exc
                raise
        for w in caught:
            print(f"warning: {w.message}", file=sys.stderr)
        saved = model.save(target)  # the library adds .npz to other names: keep the name given
        if saved != target:
            saved.replace(target)
        written = out.commit()
    q = model.pca.q()
    print(
        f"{model.activity} model: {len(rep.segments)} motions from {len({g.subject for g in rep.segments})} subjects, "
        f"N={model.n_samples + model.cyclic} samples{' (periodic: the last is the first)' if model.cyclic else ''}, m={model.n_components} (Q={q[model.n_components - 1]:.3f}), {rep.seconds:.1f} s"
    )
    print("Q(m), m=1..10: " + " ".join(f"{v:.3f}" for v in q[:10]))
    for fam, errs in rep.retarget_mm.items():
        print(f"retargeting {fam}: mean {np.mean(errs):.1f} mm over {len(errs)} trials")
    print("\n".join(describe(written)))
    return 0


def register_learn(sub) -> None:
    p = sub.add_parser("learn", help="learn a PCA motion model from motion capture")
    p.add_argument(
        "paths", nargs="*", help="BVH/AMC files or folders (LABEL=PATH for multi-activity); default: bundled"
    )
    p.add_argument("--activity", required=True, help="walk, run, golf, walk+run, ...")
    p.add_argument(
        "-o", "--output", required=True, type=checks.output_path, help="model file (written under exactly this name)"
    )
    p.add_argument(
        "--variance",
        type=checks.variance_fraction,
        default=0.9,
        help="choose m as smallest with Q(m) >= this, in (0, 1]",
    )
    p.add_argument("--components", type=checks.positive_int, help="number of eigen-motions m (overrides --variance)")
    p.add_argument("--samples", type=checks.at_least(4), help="samples per motion N (default 33 cyclic, 200 acyclic)")
    p.add_argument("--keys", help='JSON of user key frames overriding detection: {"07_01": [[62, 129, 193]], ...}')
    p.add_argument("--native", action="store_true", help="learn on the files' own joint angles (one family)")
    p.add_argument("--mirror", action="store_true", help="also learn from every trial mirrored left to right")
    p.add_argument("--keep-outliers", action="store_true", help="keep the bad cycles found (spikes, outliers)")
    _add_batch_options(p, "files read and retargeted")
    p.set_defaults(run=_learn)


def _sample(args) -> int:
    model = MotionModel.load(args.model)
    with Outputs(inputs=[args.model]) as out:
        target = out.file(args.output, "-o/--output")
        rng = np.random.default_rng(args.seed)
        alpha = model.pca.sample_alpha(rng, 1, scale=args.scale)[0]
        motion = model.synthesize(alpha, fps=args.fps, cycles=args.cycles)
        write_bvh(motion, target)
        written = out.commit()
    print(f"{len(motion)} frames at {args.fps:g} fps, alpha = {np.round(alpha, 3).tolist()}")
    print("\n".join(describe(written)))
    return 0


def register_sample(sub) -> None:
    p = sub.add_parser("sample", help="draw a motion from a model and write it as BVH")
    p.add_argument("model")
    p.add_argument("-o", "--output", required=True, type=checks.output_path, help="BVH file")
    p.add_argument("--seed", type=checks.integer, default=0)
    p.add_argument("--cycles", type=checks.positive_int, default=2, help="cycles of a cyclic model (>= 1)")
    p.add_argument(
        "--scale", type=checks.non_negative_float, default=1.0, help="multiply the prior's standard deviations"
    )
    p.add_argument("--fps", type=checks.positive_float, default=60.0)
    p.set_defaults(run=_sample)


def _report(args) -> int:
    checks.require("matplotlib", "report")
    from ..viz.report import model_report

    model = MotionModel.load(args.model)
    extra = {}
    for other in args.compare or []:
        m = MotionModel.load(other)
        extra[f"{m.activity} ({Path(other).name})"] = m
    with Outputs(inputs=[args.model, *(args.compare or [])]) as out:
        folder = out.folder(args.output, "-o/--output")
        model_report(model, folder, extra)
        written = out.commit()
    print("\n".join(describe(written, limit=20)))
    return 0


def register_report(sub) -> None:
    p = sub.add_parser("report", help="write the model figures (PNG; needs the 'viz' extra)")
    p.add_argument("model")
    p.add_argument("-o", "--output", required=True, type=checks.output_path, help="folder")
    p.add_argument("--compare", nargs="*", help="other models whose Q(m) curves share the plot (Fig. 1d)")
    p.set_defaults(run=_report)


def _tracker_options(args) -> TrackerOptions:
    return TrackerOptions(window=args.window, obs_weight_ratio=args.weights, components=args.components or None)


def _stage_progress(path: Path):
    """A progress-bar factory per stage ("tracking", "refining") of one sequence."""
    name = path.name.split(".")[0]
    return lambda stage: _progress(f"{stage} {name}")


def _evaluate(args) -> int:
    model = MotionModel.load(args.model)
    files = _motion_files(args.mocap, "MOCAP")
    options = dict(
        options=_tracker_options(args),
        joints=args.joints,
        noise_px=args.noise_px,
        drop=args.drop,
        seed=args.seed,
        view=args.view,
        skeleton=args.skeleton,
        every=args.every,
        global_style=args.global_style,
        refinement=_refinement(args),
        camera=args.camera,
        focal_scale=args.focal_scale,
        elevation=args.elevation,
        cues=args.cues,
        drop_runs=args.drop_runs,
    )
    with Outputs(inputs=[args.model, *files]) as out:
        json_out = out.file(args.json, "--json") if args.json else None
        npz_dir = out.folder(args.output, "--output") if args.output else None
        pooled = args.workers > 1 or args.scheduler is not None
        outcome = evaluate_sequences(
            model,
            files,
            workers=args.workers,
            scheduler=args.scheduler,
            progress=_task_progress if pooled else None,
            stage_progress=None if pooled else _stage_progress,
            **options,
        )
        failed = failures(outcome)
        if failed and len(failed) == len(files):
            raise ValueError(str(failed[0]) if len(files) == 1 else f"every sequence failed; the first: {failed[0]}")
        results = [r for r in outcome if not isinstance(r, TaskFailure)]
        for f, seq in zip(files, outcome, strict=True):
            if isinstance(seq, TaskFailure):
                continue
            print(
                f"{f.name}: {seq.frames} frames, 2D {seq.mean_2d_px:.2f} px, 3D {seq.mean_3d_mm:.1f} mm "
                f"(MPJPE {seq.mpjpe_mm:.1f}, PA-MPJPE {seq.pa_mpjpe_mm:.1f}), "
                f"angle {seq.mean_angle_rad:.3f} rad, {seq.frames / seq.seconds:.0f} frames/s, "
                f"outside the model {100 * (seq.outside_model_fraction or 0.0):.0f} %"
                + (f", re-initialised at frames {seq.reinitialised[:10]}" if seq.reinitialised else "")
            )
            if npz_dir is not None:
                np.savez(npz_dir / f"{f.name.split('.')[0]}.npz", **npz_arrays(seq))
        summary = aggregate(results)
        print(
            f"mean over {summary['frames']} frames: 2D {summary['mean_2d_px']:.2f} px, 3D {summary['mean_3d_mm']:.1f} mm "
            f"(MPJPE {summary['mpjpe_mm']:.1f}, PA-MPJPE {summary['pa_mpjpe_mm']:.1f}), "
            f"angle {summary['mean_angle_rad']:.3f} rad, {summary['tracking_fps']:.0f} frames/s, "
            f"outside the model {100 * (summary['outside_model_fraction'] or 0.0):.0f} %"
        )
        print(
            f"inputs: skeleton {args.skeleton}, camera {args.camera}"
            + (f" (focal x {args.focal_scale:g})" if args.focal_scale != 1.0 else "")
            + f", cues {'+'.join(args.cues)}"
        )
        for failure in failed:
            print(f"eigenmotion: error: {failure}", file=sys.stderr)
        if failed:
            summary["failed"] = [{"name": fl.name, "error": fl.error} for fl in failed]
        if json_out is not None:
            json_out.write_text(json.dumps(summary, indent=2))
        written = out.commit()
    if written:
        print("\n".join(describe(written)))
    if failed:
        print(f"eigenmotion: {len(failed)} of {len(files)} sequences failed; the others are written", file=sys.stderr)
        return 1
    return 0


def _task_progress(done: int, total: int, name: str) -> None:
    print(f"[{done}/{total}] {name}", file=sys.stderr, flush=True)


def npz_arrays(seq: SequenceResult) -> dict:
    """The arrays evaluate writes for a sequence: its arrays, the cameras (JSON) after the pose ``g``."""
    cameras = {"camera": seq.camera, "camera_true": seq.camera_true}
    out = {}
    for key, value in seq.arrays.items():
        out[key] = value
        if key == "g":
            out.update({k: np.array(json.dumps(cam.to_dict())) for k, cam in cameras.items()})
    return out


def _refinement(args) -> RefineOptions | None:
    if args.online:
        return None
    return RefineOptions(residual_sd=None) if args.on_model else RefineOptions()


def _add_tracking_options(p) -> None:
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--online", action="store_true", help="the sliding-window tracker alone, without the whole-sequence refinement"
    )
    mode.add_argument(
        "--on-model",
        action="store_true",
        help="refine without joint-angle residuals: every pose stays on the motion model",
    )
    p.add_argument("--window", type=checks.positive_int, default=3, help="frames per sliding window f (>= 1)")
    p.add_argument("--weights", type=checks.positive_float, default=1.0, help="observation / smoothness weight ratio")
    p.add_argument(
        "--components",
        type=checks.non_negative_int,
        default=TrackerOptions().components,
        help="eigen-motions the tracker uses (0: the model's m)",
    )


def register_evaluate(sub) -> None:
    p = sub.add_parser("evaluate", help="the paper's synthetic protocol: project mocap, track, measure")
    p.add_argument("model")
    p.add_argument("mocap", nargs="+", help="BVH/AMC files or folders")
    _add_tracking_options(p)
    p.add_argument("--joints", choices=["all", "paper9"], default="all")
    p.add_argument("--noise-px", type=checks.non_negative_float, default=0.0, help="2D noise sd (pixels, >= 0)")
    p.add_argument("--drop", type=checks.fraction, default=0.0, help="fraction of 2D joints dropped at random, [0, 1)")
    p.add_argument(
        "--drop-runs",
        type=checks.non_negative_float,
        default=0.0,
        metavar="SECONDS",
        help="hide the dropped joints in runs of this length, as occlusions do (0: one frame at a time)",
    )
    p.add_argument("--seed", type=checks.integer, default=0)
    p.add_argument("--view", choices=["side", "front", "diagonal", "back"], default="side")
    p.add_argument(
        "--skeleton",
        choices=["own", "model", "estimated"],
        default="own",
        help="the tracker's body: the subject's own bones (lab), the model's mean skeleton, or "
        "proportions estimated from the 2D joints with only the subject's height given",
    )
    p.add_argument(
        "--camera",
        choices=["full", "intrinsics", "guess"],
        default="full",
        help="what the tracker knows of the camera: everything, the intrinsics only (pose estimated from "
        "the person), or nothing (intrinsics guessed from the image size)",
    )
    p.add_argument(
        "--focal-scale", type=checks.positive_float, default=1.0, help="multiply the focal length given to the tracker"
    )
    p.add_argument(
        "--elevation", type=checks.elevation_deg, default=0.0, help="raise the virtual camera to look down (degrees)"
    )
    p.add_argument(
        "--cues",
        type=checks.cue_list,
        default=("joints",),
        metavar="CUES",
        help="what the tracker sees, comma-separated: joints (the 2D joints), silhouette, flow (the sequence "
        "rendered through the camera, masks by background subtraction); default joints",
    )
    p.add_argument("--every", type=checks.positive_int, default=1, help="use every k-th frame (>= 1)")
    p.add_argument("--global", dest="global_style", action="store_true", help="refine with one style for the sequence")
    p.add_argument("--json", type=checks.output_path, help="summary JSON file")
    p.add_argument("--output", type=checks.output_path, help="folder for per-sequence npz")
    _add_batch_options(p, "sequences evaluated")
    p.set_defaults(run=_evaluate)


def _add_batch_options(p, what: str) -> None:
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=checks.positive_int,
        default=1,
        help=f"{what} at once on this machine, one process each (default 1: in this process)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help=f"{what} on a Dask cluster: its scheduler's address, e.g. tcp://HOST:8786 (extra 'cluster')",
    )


TRACK_SUFFIXES = (".bvh", ".npz", ".json")


def track_prefix(output: str) -> Path:
    """The prefix of ``track``'s outputs: ``-o out/walk.take2`` writes ``out/walk.take2.bvh``, ...;
    a name that already ends in .bvh, .npz or .json loses that suffix (``-o walk.bvh``: ``walk.bvh``, ...)."""
    if output.endswith(("/", os.sep)) or Path(output).is_dir():
        raise UsageError(f"-o/--output: {output}: is a folder; give a prefix such as {Path(output) / 'walk'}")
    p = Path(output)
    return p.with_suffix("") if p.suffix.lower() in TRACK_SUFFIXES else p


def _camera_for(args, image_size: tuple[int, int] | None) -> tuple[Camera, list[str]]:
    """The camera file's camera, or one with guessed intrinsics; and what was guessed."""
    from ..shape.ground import GUESS_FOV_DEG, guess_intrinsics

    if args.camera:
        return read_camera(args.camera), []
    if image_size is None:
        raise UsageError("without --camera the image size is needed: give --image-size WxH (or --video)")
    w, h = image_size
    k = guess_intrinsics(w, h)
    note = (
        f"no camera given: intrinsics guessed for a {w}x{h} image ({GUESS_FOV_DEG:.0f} deg across its longer "
        f"side, focal {k[0, 0]:.0f} px); give --camera for better depth"
    )
    return Camera(k, np.eye(3), np.zeros(3), w, h, posed=False), [note]


def _track(args) -> int:
    from ..io.keypoints import read_keypoints
    from ..shape.ground import pose_problem
    from ..tracking import JointProjectionTerm, Tracker
    from ..tracking.pipeline import track_observations

    if args.rig and args.points:
        raise UsageError("give either --rig (cameras' keypoints) or --points (3D point clouds), not both")
    if args.rig:
        from .track_rig import track_rig

        return track_rig(args)
    if args.points:
        from .track_points import track_points

        return track_points(args)
    args.keypoints = _one_camera_keypoints(args)
    if args.frames and args.video:
        raise UsageError("give the video's frames either as --frames DIR or as --video FILE, not both")
    if args.masks and args.background:
        raise UsageError("give the masks either as --masks DIR or by --background IMG, not both")
    if args.masks or args.background:
        checks.require("PIL", "reading images (--masks, --background)")
    if args.overlay or args.frames or args.video:
        checks.require("matplotlib", "drawing the overlay (--overlay, --frames, --video)")
    if args.video:
        checks.require("av", "--video")
    if not args.keypoints and not args.video:
        raise UsageError("give the keypoints (--keypoints KP.json), or a video to detect them on (--video FILE)")
    images: list[Path] | dict | None = None
    if args.frames:
        from ..viz.report import frame_images

        if not Path(args.frames).is_dir():
            raise UsageError(f"--frames: {args.frames}: no such folder")
        images = frame_images(Path(args.frames))
    model = MotionModel.load(args.model)
    if not model.canonical:
        raise UsageError(f"{args.model}: a model learned with --native cannot track; learn it without --native")
    image_size = args.image_size
    info = None
    if args.video:
        from ..io.video import video_info

        info = video_info(args.video)
        image_size = image_size or (info["width"], info["height"])
    cam, notes = _camera_for(args, image_size)
    estimate_pose = args.estimate_camera or not cam.posed
    prefix = track_prefix(args.output)
    with Outputs(inputs=[args.model, args.camera, args.keypoints, args.video, args.masks, args.background]) as out:
        option = "-o/--output"
        bvh_out, npz_out, json_out = (out.file(f"{prefix}{suffix}", option) for suffix in TRACK_SUFFIXES)
        draw = args.overlay or args.frames or args.video
        strip_out = out.file(f"{prefix}_overlay.png", option) if draw else None
        video_out = out.file(f"{prefix}_overlay.mp4", option) if args.video else None
        frames_out = out.folder(f"{prefix}_overlay", option) if args.frames else None
        keypoints = args.keypoints
        if not keypoints:  # detect them on the video
            keypoints = keypoints_for_track(args, out.file(f"{prefix}_keypoints.json", option))
        kp = read_keypoints(keypoints, args.layout, image_size=(cam.width, cam.height))
        kp.check_image(cam.width, cam.height, keypoints)
        if kp.missing_frames:
            print(
                f"warning: {len(kp.missing_frames)} frames without a detection (first {kp.missing_frames[:5]}); "
                "tracked through by the motion model",
                file=sys.stderr,
            )
        fps = args.fps
        if info is not None:
            if (info["width"], info["height"]) != (cam.width, cam.height):
                print(
                    f"warning: {args.video} is {info['width']}x{info['height']}, the camera {cam.width}x{cam.height}",
                    file=sys.stderr,
                )
            if info["frames"] != len(kp.points):
                print(
                    f"warning: {info['frames']} frames in {args.video} for {len(kp.points)} keypoint frames",
                    file=sys.stderr,
                )
            fps = fps or info["fps"]
        fps = fps or 30.0
        if images is not None and len(images) != len(kp.points):
            print(
                f"warning: {len(images)} frames in {args.frames} for {len(kp.points)} keypoint frames; "
                "overlaying the first ones",
                file=sys.stderr,
            )
        refinement = _refinement(args)
        skeleton, body = body_inputs(args, model, refinement)

        masks = read_masks(args, len(kp.points), (cam.width, cam.height))
        silhouettes = None
        if masks is not None:
            from ..body import BodyVolume
            from ..tracking.terms.silhouette import MaskData, SilhouetteTerm

            start = skeleton if skeleton is not None else body.prior.skeleton(body.stature) if body else model.skeleton
            mask_data, volume = MaskData(masks), BodyVolume.from_skeleton(start)
            empty = int((~mask_data._frame_ok).sum())
            if empty:
                notes.append(f"{empty} frames with an empty or full mask carry no silhouette")

            def silhouettes(camera: Camera) -> SilhouetteTerm:
                return SilhouetteTerm(camera, mask_data, volume)

        def terms(camera: Camera) -> list:
            joints = [JointProjectionTerm(camera, kp.points, kp.joints, kp.confidence, huber_px=args.robust)]
            return joints + ([silhouettes(camera)] if silhouettes is not None else [])

        tracked = track_observations(
            model,
            terms,
            len(kp.points),
            fps,
            cam,
            estimate_pose=estimate_pose,
            skeleton=skeleton,
            body=body,
            camera_height=args.camera_height,
            options=_tracker_options(args),
            refinement=refinement,
            progress=_progress,
        )
        result, cam = tracked.result, tracked.camera
        if problem := pose_problem(result.joints3d, cam):
            raise MotionFileError(
                f"{problem}, or give the intrinsics only (the pose is then estimated)", args.camera or "camera"
            )
        notes += tracked.notes
        if tracked.up_to_scale:
            notes.append(
                "neither --height nor --camera-height given and the camera's pose unknown: the result is "
                "up to scale (the body at the mean height of the bundled people)"
            )
        term = terms(cam)[0]
        outside = outside_model(
            Tracker(model, result.skeleton, _tracker_options(args)), [term], result, refinement=refinement
        )
        write_bvh(result.motion(), bvh_out)
        np.savez(npz_out, **track_arrays(result, result.joints3d, outside))
        summary = {
            "frames": len(result.mu),
            "fps": fps,
            "layout": kp.layout,
            "missing_frames": kp.missing_frames,
            "reinitialised_frames": result.reinitialised,
            "mean_cost_px2": float(result.cost.mean()),
            "camera": cam.to_dict(),
            "camera_estimated": tracked.camera_estimated,
            "intrinsics_guessed": not args.camera,
            "body": {
                "estimated": tracked.body_estimated,
                "stature_m": round(tracked.stature, 4),
                "up_to_scale": tracked.up_to_scale,
                "offsets": result.skeleton.offsets.round(5).tolist(),
            },
            "notes": notes,
            **per_frame_summary(result, result.joints3d, outside),
        }
        tell_the_user(notes, model, outside)
        if "+" in model.activity:  # a multi-activity model: which activity, frame by frame
            segments = segment_labels(StyleClassifier.from_model(model, by="activity"), result.alpha, fps)
            summary["activity_segments"] = [{"activity": g.label, "start": g.start, "end": g.end} for g in segments]
            print("activity: " + ", ".join(f"{g.label} (frames {g.start}-{g.end - 1})" for g in segments))
        json_out.write_text(json.dumps(summary))
        if draw:
            from ..viz.report import overlay_frames, overlay_strip, overlay_video

            if video_out is not None:
                _, kept = overlay_video(
                    cam,
                    result.joints3d,
                    term.keypoints,
                    result.skeleton.parents,
                    Path(args.video),
                    video_out,
                    fps,
                    progress=_progress("writing video"),
                    flagged=outside.outside_model,
                )
                images = kept
            assert strip_out is not None
            overlay_strip(
                cam,
                result.joints3d,
                term.keypoints,
                result.skeleton.parents,
                strip_out,
                images=images,
                flagged=outside.outside_model,
            )
            if frames_out is not None:
                overlay_frames(
                    cam,
                    result.joints3d,
                    term.keypoints,
                    result.skeleton.parents,
                    images,
                    frames_out,
                    progress=_progress("drawing frames"),
                    flagged=outside.outside_model,
                )
        written = out.commit()
    print(
        f"tracked {len(result.mu)} frames; mean cost {result.cost.mean():.2f} px^2 per frame"
        + (f"; windows re-initialised at frames {list(result.reinitialised[:10])}" if result.reinitialised else "")
    )
    print("\n".join(describe(written)))
    return 0


def body_inputs(args, model, refinement) -> tuple:
    """``track``'s body: (a skeleton to track with, None) for ``--skeleton model`` or without the
    refinement (at ``--height`` when given), else (None, a :class:`BodyFit` to estimate it)."""
    from ..shape import BodyPrior, at_stature
    from ..tracking import BodyFit

    if args.skeleton == "model" or refinement is None:
        return (at_stature(model.skeleton, args.height) if args.height else model.skeleton), None
    return None, BodyFit(BodyPrior.bundled(), args.height)


def track_arrays(result, joints3d, outside, **extra) -> dict:
    """The arrays of ``track``'s npz (``joints3d`` in the world the user reads), and ``extra``."""
    return {
        "alpha": result.alpha,
        "mu": result.mu,
        "g": result.g,
        "joints3d": joints3d,
        "joint_names": np.array(result.skeleton.names),
        "cost": result.cost,
        "reinitialised": np.array(result.reinitialised),
        "offsets": result.skeleton.offsets,
        "outside_model": outside.outside_model,
        **extra,
    }


def per_frame_summary(result, joints3d, outside) -> dict:
    """The per-frame part of a track's JSON summary (``joints3d`` in the world the user reads)."""
    return {
        "alpha": result.alpha.tolist(),
        "mu": result.mu.tolist(),
        "g": result.g.tolist(),
        "joints3d": np.asarray(joints3d).round(5).tolist(),
        "cost": result.cost.tolist(),
        "outside_model": outside.outside_model.tolist(),
        "outside_model_fraction": outside.outside_model_fraction,
    }


def tell_the_user(notes: list[str], model, outside) -> None:
    """What was estimated, on stderr, and a warning when much of the result is outside the model."""
    for note in notes:
        print(f"note: {note}", file=sys.stderr)
    if outside.outside_model_fraction > OUTSIDE_WARNING:
        print(
            f"warning: {100 * outside.outside_model_fraction:.0f} % of the frames look outside the "
            f"{model.activity} model ({_flagged_spans(outside.outside_model)}); do not trust the result there",
            file=sys.stderr,
        )


def _flagged_spans(flags, limit: int = 5) -> str:
    """``frames 3-20, 41-60`` for the runs of True in ``flags``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(flags, int), [0]])))
    spans = [f"{a}-{b - 1}" for a, b in zip(edges[::2], edges[1::2], strict=True)]
    return "frames " + ", ".join(spans[:limit]) + (", ..." if len(spans) > limit else "")


def _one_camera_keypoints(args) -> str | None:
    """The one keypoint source of a track without --rig."""
    if args.up:
        raise UsageError("--up is the world's up axis of a --rig")
    if args.keypoints and len(args.keypoints) > 1:
        raise UsageError(
            f"--keypoints: {len(args.keypoints)} keypoint sources; several cameras need --rig RIG (one source per camera)"
        )
    return args.keypoints[0] if args.keypoints else None


def register_track(sub) -> None:
    from ..rig import UP_AXES

    p = sub.add_parser("track", help="track 2D keypoints (COCO-17, OpenPose BODY_25, MediaPipe-33) in 3D")
    p.add_argument("model")
    p.add_argument(
        "--keypoints",
        nargs="+",
        metavar="KP",
        help="keypoint JSON (or folder of OpenPose JSON); default: detect on --video. With --rig one per "
        "camera, in the rig's order, or NAME=PATH",
    )
    p.add_argument(
        "--points",
        metavar="DIR",
        help="a folder of 3D point clouds, one .npy (n x 3) or .ply per frame, metres (a depth sensor, stereo): "
        "fitted with the implicit-surface body; --up gives the clouds' up axis (default y)",
    )
    p.add_argument(
        "--rig",
        help="calibrated cameras seeing the person (Qualisys .qca.txt, EasyMocap intri.yml/extri.yml or their "
        "folder, aniposelib/Pose2Sim .toml, .json list of cameras); outputs in the rig's world",
    )
    p.add_argument(
        "--up",
        choices=UP_AXES,
        help="the rig world's up axis (default: z for Qualisys, else read off the cameras); a negative axis as --up=-z",
    )
    p.add_argument(
        "--camera",
        help="camera file (.json, OpenCV .yml, .toml rig); with only K (no R, t) its pose is "
        "estimated from the person; without a file the intrinsics are guessed from the image size",
    )
    p.add_argument(
        "--image-size", type=checks.image_size, help="WIDTHxHEIGHT of the images, when there is no --camera or --video"
    )
    p.add_argument(
        "--estimate-camera",
        action="store_true",
        help="use only the camera's intrinsics: estimate its pitch, roll and height from the person",
    )
    p.add_argument(
        "--camera-height", type=checks.camera_height_m, help="the camera's height above the floor (m), when known"
    )
    p.add_argument(
        "--skeleton",
        choices=["estimated", "model"],
        default="estimated",
        help="body proportions estimated from the keypoints (default), or the model's mean skeleton",
    )
    p.add_argument(
        "-o",
        "--output",
        required=True,
        type=checks.output_path,
        help="output prefix: writes PREFIX.bvh, PREFIX.npz, PREFIX.json (and PREFIX_overlay.*)",
    )
    p.add_argument("--layout", choices=["coco17", "body25", "body25b", "mediapipe33"])
    p.add_argument(
        "--fps", type=checks.positive_float, help="frame rate of the keypoints (default: the video's, else 30)"
    )
    p.add_argument(
        "--height", type=checks.height_m, help="the person's height (m): fixes the scale of the estimated body"
    )
    p.add_argument(
        "--robust", type=checks.positive_float, default=None, metavar="PX", help="Huber loss threshold (pixels)"
    )
    p.add_argument(
        "--overlay", action="store_true", help="also write an overlay strip PNG, one per camera (needs the 'viz' extra)"
    )
    p.add_argument("--frames", help="folder of the video's frames (.png/.jpg): overlay drawn on them, one PNG each")
    p.add_argument(
        "--masks",
        metavar="DIR",
        help="folder of foreground masks (.png, one per frame, the person bright): silhouettes tracked too",
    )
    p.add_argument(
        "--background",
        metavar="IMG",
        help="an image of the empty scene: masks by background subtraction from --frames or --video, tracked too",
    )
    p.add_argument(
        "--video",
        help="the video file (.mp4, .avi, ...): overlay drawn on its frames, written as a video "
        "(needs the 'video' extra)",
    )
    _add_tracking_options(p)
    p.set_defaults(run=_track)


def _recognise(args) -> int:
    from ..cycles import CycleDetectionError, detect_cycles, detect_swing
    from ..models import normalise, prepare_trial

    model = MotionModel.load(args.model)
    files = _motion_files(args.mocap, "MOCAP")
    clf = StyleClassifier.from_model(model, args.by, reject=not args.no_reject)
    if clf.reject is not None:
        print(f"unknown beyond a distance of {clf.reject:.2f} (calibrated leaving each training {args.by} out)")
    rows = []
    with Outputs(inputs=[args.model, *files]) as out:
        json_out = out.file(args.json, "--json") if args.json else None
        for f in files:
            if args.tracked:
                seq, res = evaluate_sequence(model, f, every=args.every, global_style=True, progress=_stage_progress(f))
                alphas = [res.alpha[0]]
                how = f"tracked from 2D ({seq.mean_3d_mm:.0f} mm 3D error), one style for the sequence"
            else:
                canon = prepare_trial(load_motion(f), native=not model.canonical).motion
                try:
                    cuts = detect_cycles(canon) if model.cyclic else [detect_swing(canon)]
                except CycleDetectionError as exc:
                    print(f"{f.name}: skipped ({exc})", file=sys.stderr)
                    continue
                alphas = [
                    model.pca.project(normalise(canon, c, model.key_phases, model.n_samples, model.cyclic)[0])
                    for c in cuts
                ]
                how = f"{len(cuts)} motion(s) projected onto the model"
            preds = [clf.predict(a) for a in alphas]
            votes: dict[str, int] = {}
            for p in preds:
                votes[p.label] = votes.get(p.label, 0) + 1
            label = max(votes, key=lambda k: (votes[k], -min(p.distance for p in preds if p.label == k)))
            ranking = preds[0].ranking[:3]
            rows.append(
                {"path": str(f), "predicted": label, "votes": votes, "ranking": ranking, "reject_distance": clf.reject}
            )
            print(
                f"{f.name}: {args.by} {label} ({how}; nearest: "
                + ", ".join(f"{lab} {d:.2f}" for lab, d in ranking)
                + ")"
            )
        if json_out is not None:
            json_out.write_text(json.dumps(rows, indent=2))
        written = out.commit()
    if written:
        print("\n".join(describe(written)))
    return 0


def register_recognise(sub) -> None:
    p = sub.add_parser("recognise", help="who (or which activity) a motion is, by nearest style")
    p.add_argument("model")
    p.add_argument("mocap", nargs="+")
    p.add_argument("--by", choices=["subject", "activity"], default="subject")
    p.add_argument("--tracked", action="store_true", help="track the 2D projections first (global style)")
    p.add_argument("--every", type=checks.positive_int, default=1, help="with --tracked: use every k-th frame")
    p.add_argument("--no-reject", action="store_true", help="always name the nearest training label (never 'unknown')")
    p.add_argument("--json", type=checks.output_path, help="predictions JSON file")
    p.set_defaults(run=_recognise)


def _bench(args) -> int:
    from ..baselines import ParticleOptions
    from ..evaluation.bench import run_bench

    model = MotionModel.load(args.model) if args.model else None
    paths = _motion_files(args.mocap, "MOCAP") if args.mocap else [data.trial("35_01").path, data.trial("07_01").path]
    with Outputs(inputs=[args.model, *paths]) as out:
        json_out = out.file(args.json, "--json") if args.json else None
        if model is None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                train = [t.path for t in data.select("walk") if t.subject not in {"35", "10"}]
                model, _ = learn(train, "walk", progress=_progress("learning the walk model"))
        result = run_bench(
            model,
            paths,
            every=args.every,
            seed=args.seed,
            condensation=ParticleOptions(particles=args.particles, layers=1),
            annealed=ParticleOptions(particles=args.annealed_particles, layers=args.layers),
            noise_px=args.noise_px,
            drop=args.drop,
            options=_tracker_options(args),
            progress=_progress("benchmark"),
            skeleton=args.skeleton,
            camera=args.camera,
        )
        lm = result["methods"]["lm"]
        print(
            f"{len(paths)} sequences, every {args.every}. frame(s); same model, likelihood and initialisation; "
            f"skeleton {args.skeleton}, camera {args.camera}"
        )
        print(
            f"{'method':16s}{'frames/s':>12s}{'3D mm':>10s}{'MPJPE':>8s}{'2D px':>9s}{'fps ratio LM/method':>22s}"
            f"{'of kinematics':>15s}"
        )
        for name, r in result["methods"].items():
            print(
                f"{name:16s}{r['fps']:12.1f}{r['mean_3d_mm']:10.1f}{r['mpjpe_mm']:8.1f}{r['mean_2d_px']:9.2f}"
                f"{lm['fps'] / r['fps']:22.1f}{100 * r['kinematics_fraction']:14.2f}%"
            )
        print(f"speed-up of LM over the annealed particle filter: {result['speedup_vs_annealed_pf']:.1f}x")
        print(
            f"LM tracking alone (without its start search): {result['lm_track_only_fps']:.0f} frames/s, "
            f"{100 * result['lm_track_only_kinematics_fraction']:.2f} % of the kinematics kernel's "
            f"{result['kinematics_fps']:.0f} frames/s in this run (FK + Jacobian, 3-frame calls)"
        )
        if json_out is not None:
            json_out.write_text(json.dumps(result, indent=2))
        written = out.commit()
    if written:
        print("\n".join(describe(written)))
    return 0


def register_bench(sub) -> None:
    p = sub.add_parser("bench", help="LM tracker vs no-prior and particle-filter baselines, one process")
    p.add_argument("mocap", nargs="*", help="sequences (default: bundled 35_01 held out, 07_01 training)")
    p.add_argument("--model", help="model file (default: learn the walk model from the bundled data)")
    p.add_argument("--every", type=checks.positive_int, default=4, help="use every k-th frame (default 4: 30 fps)")
    p.add_argument("--particles", type=checks.positive_int, default=2000, help="Condensation particles")
    p.add_argument("--annealed-particles", type=checks.positive_int, default=500)
    p.add_argument("--layers", type=checks.positive_int, default=5, help="annealing layers")
    p.add_argument("--noise-px", type=checks.non_negative_float, default=0.0)
    p.add_argument("--drop", type=checks.fraction, default=0.0)
    p.add_argument("--skeleton", choices=["own", "model", "estimated"], default="own", help="as in evaluate")
    p.add_argument("--camera", choices=["full", "intrinsics", "guess"], default="full", help="as in evaluate")
    _add_tracking_options(p)
    p.add_argument("--seed", type=checks.integer, default=0)
    p.add_argument("--json", type=checks.output_path, help="results JSON file")
    p.set_defaults(run=_bench)


DEMO_HELD_OUT = {"35", "10"}


def demo_trials() -> list[str]:
    """The bundled walks the demo can track: those of the subjects its model does not learn from."""
    return [t.name for t in data.select("walk") if t.subject in DEMO_HELD_OUT]


def _demo(args) -> int:
    checks.require("matplotlib", "demo")
    if args.trial not in demo_trials():
        raise UsageError(
            f"--trial: {args.trial!r} is not a bundled held-out walk; choose one of {', '.join(demo_trials())}"
        )
    from ..viz.report import model_report, overlay_strip

    test = data.trial(args.trial)
    started = time.perf_counter()
    with Outputs() as outputs:
        out = outputs.folder(args.output, "-o/--output")
        train = [t.path for t in data.select("walk") if t.subject not in DEMO_HELD_OUT]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model, rep = learn(train, "walk", progress=_progress("learning walk model"))
        model.save(out / "walk_model.npz")
        print(
            f"walk model: {len(rep.segments)} cycles of subjects {sorted({g.subject for g in rep.segments})}, "
            f"m={model.n_components}, Q(m)={model.pca.q(model.n_components):.3f}, learned in {rep.seconds:.1f} s"
        )
        online, _ = evaluate_sequence(
            model,
            test.path,
            TrackerOptions(window=3),
            every=args.every,
            refinement=None,
            progress=lambda stage: _progress(f"{stage} {test.name} (online)"),
        )
        seq, result = evaluate_sequence(
            model,
            test.path,
            TrackerOptions(window=3),
            every=args.every,
            progress=lambda stage: _progress(f"{stage} {test.name}"),
        )
        user, _ = evaluate_sequence(
            model,
            test.path,
            TrackerOptions(window=3),
            every=args.every,
            skeleton="estimated",
            camera="intrinsics",
            progress=lambda stage: _progress(f"{stage} {test.name} (user)"),
        )
        print(
            f"tracked held-out walk {test.name} (subject {test.subject}) from its 2D joint projections "
            f"at {seq.fps:g} fps (every {args.every}. mocap frame), {seq.frames} frames:"
        )
        print("  lab protocol (the subject's own skeleton, the full camera):")
        for label, r in (("sliding window (online)", online), ("+ whole-sequence refinement", seq)):
            print(
                f"    {label:40s} 2D {r.mean_2d_px:.2f} px, 3D {r.mean_3d_mm:.1f} mm (MPJPE {r.mpjpe_mm:.1f}), "
                f"joint angle {r.mean_angle_rad:.3f} rad; {r.frames / r.seconds:.0f} frames/s"
            )
        print("  as a user meets it (only the subject's height and the camera's intrinsics):")
        print(
            f"    {'body and camera pose estimated, refined':40s} 2D {user.mean_2d_px:.2f} px, "
            f"3D {user.mean_3d_mm:.1f} mm (MPJPE {user.mpjpe_mm:.1f}, PA-MPJPE {user.pa_mpjpe_mm:.1f}); "
            f"{user.frames / user.seconds:.0f} frames/s"
        )
        write_bvh(result.motion(), out / f"{test.name}_tracked.bvh")
        cam = seq.camera
        overlay_strip(
            cam,
            result.joints3d,
            cam.project(seq.arrays["joints3d_true"]),
            result.skeleton.parents,
            out / f"{test.name}_overlay.png",
        )
        model_report(model, out / "report")
        written = outputs.commit()
    print(
        f"wrote {len(written)} files in {args.output}/ (model, tracked BVH, overlay strip, report figures) "
        f"in {time.perf_counter() - started:.1f} s"
    )
    print(data.CREDIT)
    return 0


def register_demo(sub) -> None:
    p = sub.add_parser("demo", help="learn a walk model from the bundled data and track a held-out walk")
    p.add_argument("-o", "--output", default="eigenmotion-demo", type=checks.output_path, help="folder")
    p.add_argument("--trial", default="35_01", help="bundled held-out walk to track (subject 35 or 10)")
    p.add_argument(
        "--every", type=checks.positive_int, default=4, help="track every k-th mocap frame (4: 30 fps, as video)"
    )
    p.set_defaults(run=_demo)


REGISTRY = [
    register_info,
    register_learn,
    register_sample,
    register_report,
    register_track,
    register_evaluate,
    register_recognise,
    register_bench,
    register_demo,
    register_detect,
    register_render,
]
