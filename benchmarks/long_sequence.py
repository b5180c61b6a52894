"""Memory and speed of tracking a long sequence: does the memory grow with its length?

A walk is sampled from a walk model (one style, on a treadmill: the root stays in place, so
that one camera sees every frame), projected through a 640x480 side camera at 30 fps, and
tracked from its 2D joints by the sliding-window tracker (and, with ``--refine``, refined over
the whole sequence). Each length runs in its own process, which reports its peak resident
memory (``ru_maxrss``) before tracking (the sampled sequence and its keypoints) and after, and
the tracking speed. What the tracker has to keep is its output arrays (alpha, mu, g, angles,
joints, cost: a few hundred bytes a frame); anything beyond that per frame is growth.

    python benchmarks/long_sequence.py                       # 10^4 and 10^5 frames, the window tracker
    python benchmarks/long_sequence.py --frames 10000 --refine
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np


def _status_mb(field: str) -> float | None:
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return float(line.split()[1]) / 1024.0
    except OSError:
        pass
    return None


def current_rss_mb() -> float:
    return _status_mb("VmRSS") or float("nan")


def reset_peak() -> bool:
    """Start the peak (VmHWM) afresh from the current RSS (Linux >= 4.0), so that the peak of
    the tracking alone is measured, not that of the imports and the kernels' compilation."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
    except OSError:
        return False
    return True


def peak_rss_mb() -> float:
    """Peak resident memory since :func:`reset_peak` (else since the start; ``ru_maxrss``)."""
    hwm = _status_mb("VmHWM")
    return hwm if hwm is not None else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def child(model_path: str, frames: int, refine_too: bool, seed: int) -> dict:
    from eigenmotion.cameras import Camera
    from eigenmotion.models import MotionModel
    from eigenmotion.tracking import JointProjectionTerm, RefineOptions, Tracker, TrackerOptions, refine

    model = MotionModel.load(model_path)
    rng = np.random.default_rng(seed)
    alpha = model.pca.sample_alpha(rng, 1)[0]
    fps = 30.0
    cycles = int(np.ceil(frames / (model.mean_duration() * fps))) + 1
    motion = model.synthesize(alpha, fps=fps, cycles=cycles)[:frames]
    root = motion.root_position.copy()
    root[:, 2] = 0.0  # a treadmill: the body stays where the camera looks
    motion = replace(motion, root_position=root)
    truth = motion.positions()
    camera = Camera.look_at([4.5, 1.0, 0.0], [0.0, 0.9, 0.0], 600.0, 640, 480)
    keypoints = camera.project(truth)
    del truth
    term = JointProjectionTerm(camera, keypoints, np.arange(keypoints.shape[1]))
    tracker = Tracker(model, model.skeleton, TrackerOptions())
    # compile the kernels on a few frames first, so that the figures are the tracking's own
    tracker.track([term.subset(np.arange(10))], 10, fps)
    if refine_too:
        refine(tracker, [term.subset(np.arange(10))], tracker.track([term.subset(np.arange(10))], 10, fps))
    compile_peak = peak_rss_mb()
    reset = reset_peak()
    before_peak, before_now = peak_rss_mb(), current_rss_mb()
    started = time.perf_counter()
    result = tracker.track([term], frames, fps)
    window_s = time.perf_counter() - started
    after_window = peak_rss_mb()
    out = {
        "frames": frames,
        "peak_reset": reset,
        "peak_with_compilation_mb": round(compile_peak, 1),
        "rss_before_mb": round(before_now, 1),
        "peak_before_mb": round(before_peak, 1),
        "peak_after_window_mb": round(after_window, 1),
        "window_fps": round(frames / window_s, 1),
        "output_bytes_per_frame": int(
            sum(a.nbytes for a in (result.alpha, result.mu, result.g, result.angles, result.joints3d, result.cost))
            / frames
        ),
        "mean_cost_px2": round(float(result.cost.mean()), 3),
        "reinitialised": len(result.reinitialised),
    }
    if refine_too:
        reset_peak()
        started = time.perf_counter()
        refine(tracker, [term], result, RefineOptions())
        out["refine_fps"] = round(frames / (time.perf_counter() - started), 1)
        out["peak_refine_mb"] = round(peak_rss_mb(), 1)  # from the RSS after tracking
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--refine", action="store_true", help="also refine over the whole sequence")
    ap.add_argument("--model", help="walk model (default: learned from the bundled training walks)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write the figures here")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.model, args.frames[0], args.refine, args.seed)))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        model_path = args.model
        if model_path is None:
            from eigenmotion import data
            from eigenmotion.pipelines import learn

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                train = [t.path for t in data.select("walk") if t.subject not in {"35", "10"}]
                model, _ = learn(train, "walk")
            model_path = str(model.save(Path(tmp) / "walk.npz"))
        rows = []
        for n in args.frames:
            cmd = [
                sys.executable,
                __file__,
                "--child",
                "--frames",
                str(n),
                "--model",
                model_path,
                "--seed",
                str(args.seed),
            ]
            cmd += ["--refine"] if args.refine else []
            done = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if done.returncode != 0:
                print(done.stderr, file=sys.stderr)
                return 1
            row = json.loads(done.stdout.strip().splitlines()[-1])
            rows.append(row)
            growth = row["peak_after_window_mb"] - row["rss_before_mb"]
            print(
                f"{n:>7d} frames: window tracker {row['window_fps']:.0f} frames/s; RSS {row['rss_before_mb']:.0f} MB "
                f"before tracking (the sampled sequence and its keypoints in memory), peak while tracking "
                f"{row['peak_after_window_mb']:.0f} MB (+{growth:.1f} MB, {growth * 2**20 / n:.0f} bytes/frame; "
                f"the outputs hold {row['output_bytes_per_frame']} bytes/frame)"
                + (
                    f"; refinement {row['refine_fps']:.0f} frames/s, peak {row['peak_refine_mb']:.0f} MB"
                    if args.refine
                    else ""
                )
                + ("" if row["peak_reset"] else " [peak not resettable: includes the compilation]")
            )
            sys.stdout.flush()
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
