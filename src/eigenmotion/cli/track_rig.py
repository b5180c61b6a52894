"""``eigenmotion track MODEL --rig RIG --keypoints CAM1 CAM2 ...``: one person seen by several
calibrated cameras.

The rig's cameras are turned into the tracker's Y-up world once (:meth:`Rig.tracking_cameras`),
all cameras' keypoints go into one :class:`~eigenmotion.tracking.MultiViewJointTerm`, and the
results are turned back into the rig's world once (:meth:`Rig.to_world`): the 3D joints of the
``.npz`` and ``.json`` are in the rig's world (its units, its up axis). The BVH keeps the
tracker's Y-up world, as BVH files are read (the same ground positions, the rig's up axis made
y; the transform is in the JSON and the npz). Outputs, errors and overlays are as for one
camera (one overlay strip per camera)."""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np

from ..errors import MotionFileError
from ..io import read_rig, read_rig_keypoints, write_bvh
from ..rig import Rig
from ..tracking import MultiViewJointTerm, TrackResult
from . import checks
from .checks import UsageError
from .outputs import Outputs, describe

ONE_CAMERA_OPTIONS = (
    ("camera", "--camera"),
    ("image_size", "--image-size"),
    ("estimate_camera", "--estimate-camera"),
    ("camera_height", "--camera-height"),
    ("video", "--video"),
    ("frames", "--frames"),
)


def keypoint_sources(items: list[str], rig: Rig, rig_path: str) -> list[tuple[str, str]]:
    """(camera name, keypoint path) per camera, from ``--keypoints``: paths in the rig's camera
    order (one per camera), or ``NAME=PATH`` for some of its cameras (at least two), in the
    rig's order."""
    named = ["=" in i and not Path(i).exists() for i in items]
    if any(named) and not all(named):
        raise UsageError("--keypoints: give every camera as NAME=PATH, or only paths, in the rig's camera order")
    if not any(named):
        if len(items) != len(rig):
            raise UsageError(
                f"--keypoints: {len(items)} keypoint source{'s' * (len(items) != 1)} for the {len(rig)} cameras "
                f"of {rig_path} "
                f"({', '.join(rig.names)}); give one per camera in that order, or NAME=PATH"
            )
        return list(zip(rig.names, items, strict=True))
    pairs = [tuple(i.split("=", 1)) for i in items]
    given: dict[str, str] = {}
    for name, path in pairs:
        if name not in rig.names:
            raise UsageError(
                f"--keypoints: {name}={path}: no camera {name!r} in {rig_path} (cameras: {', '.join(rig.names)})"
            )
        if name in given:
            raise UsageError(f"--keypoints: camera {name!r} given twice")
        given[name] = path
    if len(given) < 2:
        raise UsageError("--keypoints: tracking with a rig needs the keypoints of at least two of its cameras")
    return [(n, given[n]) for n in rig.names if n in given]


def _file_part(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "camera"


def reprojection_px(term: MultiViewJointTerm, result: TrackResult) -> list[float]:
    """Per camera, the median pixel distance between the tracked joints' projections and the
    keypoints (over the frames and joints it observes); NaN for a camera that observes nothing."""
    out = []
    for c, cam in enumerate(term.cameras):
        d = np.linalg.norm(cam.project(result.joints3d[:, term.joints]) - term.keypoints[c], axis=-1)
        d = d[np.isfinite(d)]
        out.append(float(np.median(d)) if d.size else float("nan"))
    return out


def track_rig(args) -> int:
    from ..models import MotionModel
    from ..shape.ground import pose_problem
    from ..tracking import Tracker, outside_model
    from ..tracking.pipeline import track_calibrated
    from .commands import (
        TRACK_SUFFIXES,
        _progress,
        _refinement,
        _tracker_options,
        body_inputs,
        per_frame_summary,
        tell_the_user,
        track_arrays,
        track_prefix,
    )

    for attr, option in ONE_CAMERA_OPTIONS:
        if getattr(args, attr, None):
            raise UsageError(f"{option} is for one camera; with --rig the cameras are the rig's")
    if not args.keypoints:
        raise UsageError("--rig needs its cameras' keypoints: --keypoints CAM1 CAM2 ... (or NAME=PATH ...)")
    if args.overlay:
        checks.require("matplotlib", "drawing the overlay (--overlay)")
    model = MotionModel.load(args.model)
    if not model.canonical:
        raise UsageError(f"{args.model}: a model learned with --native cannot track; learn it without --native")
    rig = read_rig(args.rig, args.up)
    sources = keypoint_sources(args.keypoints, rig, args.rig)
    rig = rig.select([name for name, _ in sources])
    prefix = track_prefix(args.output)
    with Outputs(inputs=[args.model, args.rig, *(p for _, p in sources)]) as out:
        option = "-o/--output"
        bvh_out, npz_out, json_out = (out.file(f"{prefix}{suffix}", option) for suffix in TRACK_SUFFIXES)
        strips = (
            {n: out.file(f"{prefix}_overlay_{_file_part(n)}.png", option) for n in rig.names} if args.overlay else {}
        )
        kp = read_rig_keypoints(sources, args.layout, image_sizes={c.name: (c.width, c.height) for c in rig.cameras})
        for (name, path), cam in zip(sources, rig.cameras, strict=True):
            try:
                kp.view(name).check_image(cam.width, cam.height, path)
            except MotionFileError as exc:
                raise MotionFileError(f"camera {name!r}: {exc.reason}", exc.path) from exc
        notes = [*rig.notes, *kp.notes]
        for name, missing in kp.missing_frames.items():
            if missing:
                print(
                    f"warning: camera {name!r}: {len(missing)} frames without a detection (first {missing[:5]})",
                    file=sys.stderr,
                )
        seen = kp.frames_seen
        if np.any(seen < 2):
            few = np.flatnonzero(seen < 2)
            print(
                f"warning: {len(few)} frames seen by fewer than two cameras (first {few[:5].tolist()}); "
                "tracked through by the motion model",
                file=sys.stderr,
            )
        fps = args.fps or 30.0
        refinement = _refinement(args)
        skeleton, body = body_inputs(args, model, refinement)
        term = MultiViewJointTerm(rig.tracking_cameras(), kp.points, kp.joints, kp.confidence, huber_px=args.robust)
        options = _tracker_options(args)
        tracked = track_calibrated(
            model,
            [term],
            kp.n_frames,
            fps,
            skeleton=skeleton,
            body=body,
            options=options,
            refinement=refinement,
            progress=_progress,
        )
        result = tracked.result
        if problem := pose_problem(result.joints3d, term.cameras[0]):
            raise MotionFileError(f"{problem.split(';')[0]}: is the rig's world {rig.up} up? (give --up)", args.rig)
        notes += tracked.notes
        outside = outside_model(Tracker(model, result.skeleton, options), [term], result, refinement=refinement)
        joints_world = rig.to_world(result.joints3d)
        reprojection = reprojection_px(term, result)
        write_bvh(result.motion(), bvh_out)
        np.savez(
            npz_out,
            **track_arrays(result, joints_world, outside),
            cameras=np.array(rig.names),
            reprojection_px=np.array(reprojection),
            world_from_tracking=rig.world_from_tracking,
        )
        summary = {
            "frames": kp.n_frames,
            "fps": fps,
            "layout": kp.layout,
            "cameras": [c.to_dict() for c in rig.cameras],
            "rig": {
                "source": str(args.rig),
                "up": rig.up,
                "world_from_tracking": rig.world_from_tracking.tolist(),
                "joints3d": "the rig's world",
                "g_and_bvh": "the tracker's world (y up): x_world = world_from_tracking @ x",
            },
            "missing_frames": kp.missing_frames,
            "frames_seen_by_fewer_than_two_cameras": np.flatnonzero(seen < 2).tolist(),
            "reinitialised_frames": result.reinitialised,
            "mean_cost_px2": float(result.cost.mean()),
            "reprojection_px": dict(zip(rig.names, reprojection, strict=True)),
            "body": {
                "estimated": tracked.body_estimated,
                "stature_m": round(tracked.stature, 4),
                "offsets": result.skeleton.offsets.round(5).tolist(),
            },
            "notes": notes,
            **per_frame_summary(result, joints_world, outside),
        }
        tell_the_user(notes, model, outside)
        json_out.write_text(json.dumps(summary))
        if strips:
            from ..viz.report import overlay_strip

            for c, cam in enumerate(rig.cameras):
                overlay_strip(
                    cam,
                    joints_world,
                    kp.points[c],
                    result.skeleton.parents,
                    strips[cam.name],
                    flagged=outside.outside_model,
                )
        written = out.commit()
    print(
        f"tracked {kp.n_frames} frames seen by {len(rig)} cameras; mean cost {result.cost.mean():.2f} px^2 per frame"
        + (f"; windows re-initialised at frames {list(result.reinitialised[:10])}" if result.reinitialised else "")
    )
    print(
        "reprojection (median px): " + ", ".join(f"{n} {v:.1f}" for n, v in zip(rig.names, reprojection, strict=True))
    )
    print("\n".join(describe(written)))
    return 0
