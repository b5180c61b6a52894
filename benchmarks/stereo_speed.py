"""Tracking from 3D point clouds on the implicit-surface body: speed and accuracy.

    python benchmarks/stereo_speed.py [--points 2000] [--every 4] [--noise 0.01] [--outliers 0.15]

A held-out walk (CMU 35_01, 30 fps with ``--every 4``) is posed on its own canonical body; each
frame's cloud is ``--points`` points drawn uniformly over the body's ellipsoids (all around the
body, as a rig's merged clouds; no occlusion), moved by Gaussian noise of ``--noise`` metres,
with a fraction ``--outliers`` replaced by points uniform in a 3 m box about the person. The
tracker (walk model of subjects 02, 06, 07, 08; the subject's own skeleton) sees nothing else.
Printed: the start search's time, the window's frames/s after it, the refinement's frames/s,
the mean 3D joint error, and the kinematics kernel's frames/s measured in the same run (the
machine's reference, as in ``eigenmotion bench``).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from eigenmotion import data, load_motion
from eigenmotion.body import BodyVolume
from eigenmotion.evaluation.bench import kinematics_rate
from eigenmotion.kinematics import pose_body
from eigenmotion.pipelines import learn
from eigenmotion.retarget import retarget
from eigenmotion.tracking import RefineOptions, Tracker, refine
from eigenmotion.tracking.terms import ImplicitSurfaceTerm, PointClouds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--every", type=int, default=4)
    ap.add_argument("--noise", type=float, default=0.01)
    ap.add_argument("--outliers", type=float, default=0.15)
    ap.add_argument("--trial", default="35_01")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    model, _ = learn([t.path for t in data.select("walk") if t.subject in {"02", "06", "07", "08"}], "walk")
    motion = retarget(load_motion(data.trial(args.trial).path), exact=True).motion[:: args.every]
    skel, n, fps = motion.skeleton, len(motion), 120.0 / args.every
    body = pose_body(skel, motion.root_position, motion.root_rotation, motion.angles)
    truth = body.positions
    vol = BodyVolume.from_skeleton(skel)
    rng = np.random.default_rng(0)
    parts = rng.integers(0, vol.n_parts, size=(n, args.points))
    sphere = rng.normal(size=(n, args.points, 3))
    sphere /= np.linalg.norm(sphere, axis=-1, keepdims=True)
    x, _ = vol.place(body).points_at(parts, sphere)
    x = x + rng.normal(scale=args.noise, size=x.shape)
    k = int(args.outliers * args.points)
    x[:, :k] = truth[:, None, 0] + rng.uniform(-1.5, 1.5, size=(n, k, 3))
    term = ImplicitSurfaceTerm(PointClouds(x), vol)
    tracker = Tracker(model, skel)
    term.residuals(np.arange(3), pose_body(skel, truth[:3, 0], motion.root_rotation[:3], motion.angles[:3], True))

    t0 = time.perf_counter()
    mu0, g0 = tracker.initialise([term], n, fps)
    t1 = time.perf_counter()
    online = tracker.track([term], n, fps, mu0=mu0, g0=g0)
    t2 = time.perf_counter()
    refined = refine(tracker, [term], online, RefineOptions())
    t3 = time.perf_counter()
    kin = kinematics_rate()

    def err(r):
        return 1000 * np.linalg.norm(r.joints3d - truth, axis=-1).mean()

    print(
        f"{args.trial}: {n} frames at {fps:.0f} fps, {args.points} points a frame ({100 * args.outliers:.0f} % outliers, "
        f"{1000 * args.noise:.0f} mm noise), the subject's own skeleton"
    )
    print(f"start search   : {t1 - t0:6.2f} s")
    print(
        f"window         : {n / (t2 - t1):7.1f} frames/s   3D {err(online):5.1f} mm   restarts {len(online.reinitialised)}"
    )
    print(f"refinement     : {n / (t3 - t2):7.1f} frames/s   3D {err(refined):5.1f} mm")
    print(f"kinematics kernel (FK + Jacobian, 3-frame calls) in this run: {kin:.0f} frames/s")


if __name__ == "__main__":
    main()
