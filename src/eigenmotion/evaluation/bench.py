"""LM tracker against the baselines, in one process, on the same sequences and likelihood."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from ..baselines import ParticleOptions, track_no_prior, track_particles
from ..models import MotionModel
from ..tracking import RefineOptions, Tracker, TrackerOptions, refine
from .protocol import SequenceResult, aggregate, score, synthetic_sequence


def run_bench(
    model: MotionModel, paths: Sequence[str | Path], every: int = 4, seed: int = 0,
    condensation: ParticleOptions | None = None, annealed: ParticleOptions | None = None,
    options: TrackerOptions | None = None, noise_px: float = 0.0, drop: float = 0.0,
    progress: Callable[[int, int], None] | None = None,
) -> dict:  # fmt: skip
    """Frames/s and 3D error of each method. All methods start from the same automatic
    initialisation (phase, heading and root of the LM tracker's start search), whose time
    is counted for every method. ``lm`` is the online sliding-window tracker (the paper's
    method); ``lm_refined`` adds the whole-sequence refinement, its time included.
    ``progress(done, total)`` is told after each method on each sequence."""
    condensation = condensation or ParticleOptions(particles=2000, layers=1)
    annealed = annealed or ParticleOptions(particles=500, layers=5)
    per_method: dict[str, list[SequenceResult]] = {
        "lm": [], "lm_refined": [], "no_prior": [], "condensation": [], "annealed_pf": []
    }  # fmt: skip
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
        skel = seq.truth_canonical.skeleton
        term = seq.term()
        tracker = Tracker(model, skel, options or TrackerOptions())
        started = time.perf_counter()
        mu0, g0 = tracker.initialise([term], seq.n_frames, seq.fps)
        init_s = time.perf_counter() - started
        started = time.perf_counter()
        res = tracker.track([term], seq.n_frames, seq.fps, mu0=mu0, g0=g0)
        track_only[0] += time.perf_counter() - started
        track_only[1] += seq.n_frames
        lm_s = time.perf_counter() - started + init_s
        per_method["lm"].append(score(seq, res, lm_s))
        step(done + 1)
        started = time.perf_counter()
        res = refine(tracker, [term], res, RefineOptions())
        per_method["lm_refined"].append(score(seq, res, time.perf_counter() - started + lm_s))
        step(done + 2)
        x0 = np.concatenate([g0[0], model.pose(mu0[:1], np.zeros(model.n_components)).pose[0]])
        started = time.perf_counter()
        res = track_no_prior(skel, [term], x0, seq.n_frames, seq.fps)
        per_method["no_prior"].append(score(seq, res, time.perf_counter() - started + init_s))
        step(done + 3)
        rate = float(mu0[1] - mu0[0]) if len(mu0) > 1 else 0.0
        for name, popt in (("condensation", condensation), ("annealed_pf", annealed)):
            started = time.perf_counter()
            res = track_particles(
                tracker.model, skel, [term], seq.n_frames, seq.fps, float(mu0[0]), g0[0], rate, rng, popt
            )
            per_method[name].append(score(seq, res, time.perf_counter() - started + init_s))
            done += 1
            step(done + 3)
    methods = {}
    for name, results in per_method.items():
        agg = aggregate(results)
        methods[name] = {"fps": agg["tracking_fps"], "mean_3d_mm": agg["mean_3d_mm"], "mean_2d_px": agg["mean_2d_px"],
                         "frames": agg["frames"]}  # fmt: skip
    return {
        "methods": methods,
        "speedup_vs_annealed_pf": methods["lm"]["fps"] / max(methods["annealed_pf"]["fps"], 1e-12),
        "speedup_vs_condensation": methods["lm"]["fps"] / max(methods["condensation"]["fps"], 1e-12),
        "lm_track_only_fps": track_only[1] / max(track_only[0], 1e-12),
        "lm_components": tracker.m,
        "sequences": [str(p) for p in paths],
        "noise_px": noise_px,
        "drop": drop,
        "every": every,
        "particles": {"condensation": condensation.particles, "annealed_pf": [annealed.particles, annealed.layers]},
    }
