"""Rendering speed at 640x480, one process, one core's worth of work.

Prints frames/s of the compiled ray caster (each ellipsoid tested only on the tiles its
silhouette's box covers) next to its plain numpy twin (every pixel's ray against every
ellipsoid, ``cast_reference``) on the same frames, then of whole frames (ray casting,
texture, shading, background, sensor noise), for a bundled walk in the synthetic protocol's
virtual camera; and once more with lens distortion.

    python benchmarks/render_speed.py [--trial 35_01] [--every 4] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np

from eigenmotion import data, load_motion
from eigenmotion.kinematics import pose_body
from eigenmotion.render import CameraRays, Renderer, RenderOptions, body_volume_for, cast, cast_reference, mocap_scene


def each(fn, items) -> None:
    """``fn`` on every item, keeping no result (as a renderer that writes its frames does)."""
    for item in items:
        fn(item)


def rate(fn, frames: int, min_time: float = 1.0) -> float:
    fn()  # compile / warm up
    n, start = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_time:
            return n * frames / elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trial", default="35_01")
    ap.add_argument("--every", type=int, default=4)
    ap.add_argument("--json")
    args = ap.parse_args()
    scene = mocap_scene(load_motion(data.trial(args.trial).path), every=args.every)
    m = scene.motion
    volume = body_volume_for(m)
    body = pose_body(m.skeleton, m.root_position, m.root_rotation, m.angles)
    chunk = 16
    bodies = [
        pose_body(m.skeleton, m.root_position[s : s + chunk], m.root_rotation[s : s + chunk], m.angles[s : s + chunk])
        for s in range(0, len(m), chunk)
    ]
    placed = [volume.place(b) for b in bodies]
    reference_frames = volume.place(pose_body(m.skeleton, m.root_position[:2], m.root_rotation[:2], m.angles[:2]))
    results: dict[str, float] = {}
    cameras = {"pinhole": scene.camera, "distorted": replace(scene.camera, dist=np.array([-0.2, 0.05, 0.0, 0.0, 0.0]))}
    for name, cam in cameras.items():
        rays = CameraRays.of(cam)
        results[f"{name}_cast"] = rate(lambda rays=rays: each(lambda p: cast(p, rays), placed), len(m))
        results[f"{name}_cast_reference"] = rate(lambda rays=rays: cast_reference(reference_frames, rays), 2)
        renderer = Renderer(cam, volume, RenderOptions(noise=2.0))
        results[f"{name}_frames"] = rate(lambda r=renderer: each(r.render, bodies), len(m))
    coverage = float(cast(volume.place(body), CameraRays.of(scene.camera)).masks.mean())
    print(
        f"{args.trial} every {args.every}: {len(m)} frames at 640x480, {volume.n_parts} ellipsoids, "
        f"the body on {100 * coverage:.1f} % of the pixels"
    )
    print(f"{'frames/s':34s}{'pinhole':>12s}{'distorted':>12s}")
    for key, label in (
        ("cast", "ray casting, compiled"),
        ("cast_reference", "ray casting, numpy reference"),
        ("frames", "whole frames (cast, texture, noise)"),
    ):
        print(f"{label:34s}{results[f'pinhole_{key}']:12.1f}{results[f'distorted_{key}']:12.1f}")
    for name in cameras:
        print(
            f"compiled / reference ray casting ({name}): {results[f'{name}_cast'] / results[f'{name}_cast_reference']:.0f}x"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
