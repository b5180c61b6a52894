"""``eigenmotion track MODEL --points DIR``: one person's 3D point clouds (a depth sensor, a
stereo tool), one file per frame, fitted with the implicit-surface body
(:class:`~eigenmotion.tracking.terms.ImplicitSurfaceTerm`).

The clouds are in metres in the user's world, whose up axis is ``--up`` (default y); they are
turned into the tracker's Y-up world once and the results back once: the 3D joints of the
``.npz`` and ``.json`` are in the user's world, the BVH in the tracker's (the transform is in
both). The clouds fix the scale: without ``--height`` the stature is estimated with the
proportions."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io import write_bvh
from ..io.point_clouds import cloud_files, read_point_cloud
from ..rig import up_rotation
from .checks import UsageError
from .outputs import Outputs, describe

POINTS_PER_FRAME = 2000  # a frame's cloud is subsampled (seeded) to at most this many points

NOT_FOR_POINTS = (
    ("camera", "--camera"),
    ("image_size", "--image-size"),
    ("estimate_camera", "--estimate-camera"),
    ("camera_height", "--camera-height"),
    ("video", "--video"),
    ("frames", "--frames"),
    ("masks", "--masks"),
    ("background", "--background"),
    ("keypoints", "--keypoints"),
    ("rig", "--rig"),
    ("overlay", "--overlay"),
)


def track_points(args) -> int:
    from ..body import BodyVolume
    from ..models import MotionModel
    from ..shape import stature
    from ..tracking import Tracker, outside_model
    from ..tracking.pipeline import track_metric
    from ..tracking.terms import ImplicitSurfaceTerm, PointClouds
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

    for attr, option in NOT_FOR_POINTS:
        if getattr(args, attr, None):
            raise UsageError(f"{option} does not go with --points (the clouds are already 3D)")
    model = MotionModel.load(args.model)
    if not model.canonical:
        raise UsageError(f"{args.model}: a model learned with --native cannot track; learn it without --native")
    files = cloud_files(args.points)
    up = args.up or "y"
    rot = up_rotation(up)  # tracker (x, y, z) = rot @ user (x, y, z)
    prefix = track_prefix(args.output)
    with Outputs(inputs=[args.model, args.points]) as out:
        bvh_out, npz_out, json_out = (out.file(f"{prefix}{suffix}", "-o/--output") for suffix in TRACK_SUFFIXES)
        clouds = [read_point_cloud(f) @ rot.T for f in files]
        empty = [k for k, c in enumerate(clouds) if len(c) == 0]
        if len(empty) == len(clouds):
            raise UsageError(f"--points {args.points}: every cloud is empty")
        fps = args.fps or 30.0
        refinement = _refinement(args)
        skeleton, body = body_inputs(args, model, refinement)
        start = skeleton if skeleton is not None else body.prior.skeleton(body.stature) if body else model.skeleton
        term = ImplicitSurfaceTerm(PointClouds.from_frames(clouds, POINTS_PER_FRAME), BodyVolume.from_skeleton(start))
        options = _tracker_options(args)
        result, notes = track_metric(
            model,
            [term],
            len(clouds),
            fps,
            skeleton=skeleton,
            body=body,
            options=options,
            refinement=refinement,
            progress=_progress,
        )
        if empty:
            notes.append(f"{len(empty)} frames with an empty cloud (first {empty[:5]}), tracked through by the model")
        outside = outside_model(Tracker(model, result.skeleton, options), [term], result, refinement=refinement)
        joints_world = result.joints3d @ rot  # back into the user's world
        world_from_tracking = np.eye(4)
        world_from_tracking[:3, :3] = rot.T
        write_bvh(result.motion(), bvh_out)
        np.savez(npz_out, **track_arrays(result, joints_world, outside, world_from_tracking=world_from_tracking))
        summary = {
            "frames": len(clouds),
            "fps": fps,
            "points": {
                "source": str(args.points),
                "files": [Path(f).name for f in files],
                "per_frame": [len(c) for c in clouds],
                "up": up,
                "world_from_tracking": world_from_tracking.tolist(),
                "joints3d": "the clouds' world",
                "g_and_bvh": "the tracker's world (y up): x_world = world_from_tracking @ x",
            },
            "empty_frames": empty,
            "reinitialised_frames": result.reinitialised,
            "body": {
                "estimated": skeleton is None,
                "stature_m": round(stature(result.skeleton), 4),
                "offsets": result.skeleton.offsets.round(5).tolist(),
            },
            "notes": notes,
            **per_frame_summary(result, joints_world, outside),
        }
        tell_the_user(notes, model, outside)
        json_out.write_text(json.dumps(summary))
        written = out.commit()
    print(
        f"tracked {len(clouds)} frames of point clouds ({int(np.median([len(c) for c in clouds]))} points a frame, "
        f"median)"
        + (f"; windows re-initialised at frames {list(result.reinitialised[:10])}" if result.reinitialised else "")
    )
    print("\n".join(describe(written)))
    return 0
