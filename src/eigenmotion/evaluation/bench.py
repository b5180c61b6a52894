"""LM tracker against the baselines, in one process, on the same sequences and likelihood."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from functools import partial
from pathlib import Path

import numpy as np

from ..baselines import ParticleOptions, track_no_prior, track_particles
from ..models import MotionModel
from ..tracking import JointProjectionTerm, RefineOptions, Tracker, TrackerOptions, refine
from ..tracking.pipeline import track_observations
from .protocol import (
    CAMERAS,
    SKELETONS,
    SequenceResult,
    aggregate,
    projection_terms,
    protocol_inputs,
    score,
    synthetic_sequence,
)


def kinematics_rate(min_seconds: float = 0.5) -> float:
    """Frames/s of the compiled forward kinematics + Jacobian of the canonical body in 3-frame
    calls (the window's shape), measured now: the machine's reference rate for ``bench``."""
    from ..kinematics import forward_with_jacobian
    from ..retarget.canonical import canonical_skeleton

    skel = canonical_skeleton()
    rng = np.random.default_rng(0)
    t, r, a = rng.normal(size=(3, 3)), 0.3 * rng.normal(size=(3, 3)), 0.3 * rng.normal(size=(3, skel.n_dofs))
    forward_with_jacobian(skel, t, r, a)  # compiled before the clock
    calls, started = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - started) < min_seconds or calls == 0:
        forward_with_jacobian(skel, t, r, a)
        calls += 1
    return 3 * calls / elapsed


def run_bench(
    model: MotionModel,
    paths: Sequence[str | Path],
    every: int = 4,
    seed: int = 0,
    condensation: ParticleOptions | None = None,
    annealed: ParticleOptions | None = None,
    options: TrackerOptions | None = None,
    noise_px: float = 0.0,
    drop: float = 0.0,
    skeleton: str = "own",
    camera: str = "full",
    progress: Callable[[int, int], None] | None = None,
) -> dict:
    """Frames/s and 3D error of each method. All methods start from the same automatic
    initialisation (phase, heading and root of the LM tracker's start search), whose time
    is counted for every method. ``lm`` is the online sliding-window tracker (the paper's
    method); ``lm_refined`` adds the whole-sequence refinement, its time included.

    ``skeleton`` and ``camera`` are the protocol's (:func:`evaluate_sequence`): with
    ``"estimated"`` every method tracks with the body prior's mean skeleton at the subject's
    height and ``lm_refined`` estimates the proportions; with a camera other than ``"full"``
    the camera's pose is first estimated by the LM pipeline (its time counted for every
    method) and every method tracks through that camera. ``progress(done, total)`` is told
    after each method on each sequence. ``kinematics_fps`` is the kinematics kernel's own rate
    (:func:`kinematics_rate`) in the same run, and each method's ``kinematics_fraction`` its
    frames/s over that: figures that carry from one machine to another."""
    if skeleton not in SKELETONS or camera not in CAMERAS:
        raise ValueError(f"skeleton must be one of {SKELETONS}, camera one of {CAMERAS}")
    condensation = condensation or ParticleOptions(particles=2000, layers=1)
    annealed = annealed or ParticleOptions(particles=500, layers=5)
    per_method: dict[str, list[SequenceResult]] = {
        "lm": [],
        "lm_refined": [],
        "no_prior": [],
        "condensation": [],
        "annealed_pf": [],
    }
    rng = np.random.default_rng(seed)
    track_only = [0.0, 0]
    steps = len(per_method) * len(paths)

    def step(done: int) -> None:
        if progress:
            progress(done, steps)

    step(0)
    for p_index, path in enumerate(paths):
        done = p_index * len(per_method)
        seq = synthetic_sequence(path, every=every, seed=seed, noise_px=noise_px, drop=drop)
        opts = options or TrackerOptions()
        cam, skel_given, body = protocol_inputs(model, seq, path, skeleton, camera, 1.0, opts)
        if body is not None:  # the baselines track with the prior's mean body at the subject's height
            skel = body.prior.skeleton(body.stature)
        else:
            assert skel_given is not None
            skel = skel_given
        started = time.perf_counter()
        if camera != "full":
            terms = partial(projection_terms, keypoints=seq.keypoints, joints=seq.joints)
            cam = track_observations(
                model,
                terms,
                seq.n_frames,
                seq.fps,
                cam,
                estimate_pose=True,
                skeleton=skel,
                options=opts,
                refinement=None,
            ).camera
        term = JointProjectionTerm(cam, seq.keypoints, seq.joints)
        tracker = Tracker(model, skel, options or TrackerOptions())
        mu0, g0 = tracker.initialise([term], seq.n_frames, seq.fps)
        init_s = time.perf_counter() - started
        started = time.perf_counter()
        res = tracker.track([term], seq.n_frames, seq.fps, mu0=mu0, g0=g0)
        track_only[0] += time.perf_counter() - started
        track_only[1] += seq.n_frames
        lm_s = time.perf_counter() - started + init_s
        per_method["lm"].append(score(seq, res, camera=cam, seconds=lm_s))
        step(done + 1)
        started = time.perf_counter()
        res = refine(tracker, [term], res, RefineOptions(), body)
        per_method["lm_refined"].append(score(seq, res, camera=cam, seconds=time.perf_counter() - started + lm_s))
        step(done + 2)
        x0 = np.concatenate([g0[0], model.pose(mu0[:1], np.zeros(model.n_components)).pose[0]])
        started = time.perf_counter()
        res = track_no_prior(skel, [term], x0, seq.n_frames, seq.fps)
        per_method["no_prior"].append(score(seq, res, camera=cam, seconds=time.perf_counter() - started + init_s))
        step(done + 3)
        rate = float(mu0[1] - mu0[0]) if len(mu0) > 1 else 0.0
        for name, popt in (("condensation", condensation), ("annealed_pf", annealed)):
            started = time.perf_counter()
            res = track_particles(
                tracker.model, skel, [term], seq.n_frames, seq.fps, float(mu0[0]), g0[0], rate, rng, popt
            )
            per_method[name].append(score(seq, res, camera=cam, seconds=time.perf_counter() - started + init_s))
            done += 1
            step(done + 3)
    methods = {}
    for name, results in per_method.items():
        agg = aggregate(results)
        methods[name] = {
            "fps": agg["tracking_fps"],
            "mean_3d_mm": agg["mean_3d_mm"],
            "mpjpe_mm": agg["mpjpe_mm"],
            "pa_mpjpe_mm": agg["pa_mpjpe_mm"],
            "mean_2d_px": agg["mean_2d_px"],
            "frames": agg["frames"],
        }
    kin = kinematics_rate()
    for entry in methods.values():
        entry["kinematics_fraction"] = entry["fps"] / kin
    return {
        "methods": methods,
        "kinematics_fps": kin,
        "lm_track_only_kinematics_fraction": track_only[1] / max(track_only[0], 1e-12) / kin,
        "speedup_vs_annealed_pf": methods["lm"]["fps"] / max(methods["annealed_pf"]["fps"], 1e-12),
        "speedup_vs_condensation": methods["lm"]["fps"] / max(methods["condensation"]["fps"], 1e-12),
        "lm_track_only_fps": track_only[1] / max(track_only[0], 1e-12),
        "lm_components": tracker.m,
        "sequences": [str(p) for p in paths],
        "noise_px": noise_px,
        "skeleton": skeleton,
        "camera": camera,
        "drop": drop,
        "every": every,
        "particles": {"condensation": condensation.particles, "annealed_pf": [annealed.particles, annealed.layers]},
    }
