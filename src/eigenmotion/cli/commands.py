"""Sub-commands. Each ``register_*`` adds one parser whose ``run`` does the work."""

from __future__ import annotations

import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from .. import data
from ..cameras import Camera
from ..evaluation import aggregate, evaluate_sequence
from ..io import find_motion_files, load_motion, read_camera, write_bvh
from ..models import MotionModel, learn
from ..recognition import StyleClassifier, segment_labels
from ..tracking import RefineOptions, TrackerOptions, outside_model, refine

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


def _info(args) -> int:
    files = find_motion_files(args.paths)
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


def _progress(label: str):
    def report(done: int, total: int, *_: object) -> None:
        width = 30
        filled = int(width * done / max(total, 1))
        sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return report


def _sources(items: list[str], activity: str) -> list:
    """PATH or LABEL=PATH; no paths: the bundled trials of the activity (or of each part of a+b)."""
    if not items:
        out: list = []
        extra = data.subject35_walks_and_jogs()
        for part in activity.split("+"):
            trials = data.select(part)
            more = [(lab, m) for lab, m in extra if lab == part]
            if not trials and not more:
                raise ValueError(f"no bundled trials of activity {part!r}; give PATHS")
            out.extend([(part, t.path) for t in trials] + more)
        return out
    return [tuple(i.split("=", 1)) if "=" in i and not Path(i).exists() else i for i in items]


def _read_keys(path: str | None) -> dict | None:
    if path is None:
        return None
    from ..errors import MotionFileError

    try:
        keys = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise MotionFileError(f"cannot read key frames: {exc}", path) from exc
    if not isinstance(keys, dict) or not all(isinstance(v, list) for v in keys.values()):
        raise MotionFileError('key frames must be {"trial": [[frame, ...], ...], ...}', path)
    return keys


def _learn(args) -> int:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model, rep = learn(
            _sources(args.paths, args.activity), args.activity, n_samples=args.samples, variance=args.variance,
            n_components=args.components, progress=_progress("learning"), key_frames=_read_keys(args.keys),
            native=args.native, mirror=args.mirror,
        )  # fmt: skip
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    out = model.save(args.output)
    q = model.pca.q()
    print(f"{model.activity} model: {len(rep.segments)} motions from {len({g.subject for g in rep.segments})} subjects, "
          f"N={model.n_samples + model.cyclic} samples{' (periodic: the last is the first)' if model.cyclic else ''}, m={model.n_components} (Q={q[model.n_components - 1]:.3f}), {rep.seconds:.1f} s")  # fmt: skip
    print("Q(m), m=1..10: " + " ".join(f"{v:.3f}" for v in q[:10]))
    for fam, errs in rep.retarget_mm.items():
        print(f"retargeting {fam}: mean {np.mean(errs):.1f} mm over {len(errs)} trials")
    print(f"wrote {out}")
    return 0


def register_learn(sub) -> None:
    p = sub.add_parser("learn", help="learn a PCA motion model from motion capture")
    p.add_argument(
        "paths", nargs="*", help="BVH/AMC files or folders (LABEL=PATH for multi-activity); default: bundled"
    )
    p.add_argument("--activity", required=True, help="walk, run, golf, walk+run, ...")
    p.add_argument("-o", "--output", required=True, help="model file (.npz)")
    p.add_argument("--variance", type=float, default=0.9, help="choose m as smallest with Q(m) >= this")
    p.add_argument("--components", type=int, help="number of eigen-motions m (overrides --variance)")
    p.add_argument("--samples", type=int, help="samples per motion N (default 33 cyclic, 200 acyclic)")
    p.add_argument("--keys", help='JSON of user key frames overriding detection: {"07_01": [[62, 129, 193]], ...}')
    p.add_argument("--native", action="store_true", help="learn on the files' own joint angles (one family)")
    p.add_argument("--mirror", action="store_true", help="also learn from every trial mirrored left to right")
    p.set_defaults(run=_learn)


def _sample(args) -> int:
    model = MotionModel.load(args.model)
    rng = np.random.default_rng(args.seed)
    alpha = model.pca.sample_alpha(rng, 1, scale=args.scale)[0]
    motion = model.synthesize(alpha, fps=args.fps, cycles=args.cycles)
    write_bvh(motion, args.output)
    print(f"wrote {args.output}: {len(motion)} frames, alpha = {np.round(alpha, 3).tolist()}")
    return 0


def register_sample(sub) -> None:
    p = sub.add_parser("sample", help="draw a motion from a model and write it as BVH")
    p.add_argument("model")
    p.add_argument("-o", "--output", required=True)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--cycles", type=int, default=2)
    p.add_argument("--scale", type=float, default=1.0, help="multiply the prior's standard deviations")
    p.add_argument("--fps", type=float, default=60.0)
    p.set_defaults(run=_sample)


def _report(args) -> int:
    from ..viz.report import model_report

    model = MotionModel.load(args.model)
    extra = {}
    for other in args.compare or []:
        m = MotionModel.load(other)
        extra[f"{m.activity} ({Path(other).name})"] = m
    files = model_report(model, Path(args.output), extra)
    for f in files:
        print(f"wrote {f}")
    return 0


def register_report(sub) -> None:
    p = sub.add_parser("report", help="write the model figures (PNG)")
    p.add_argument("model")
    p.add_argument("-o", "--output", required=True, help="folder")
    p.add_argument("--compare", nargs="*", help="other models whose Q(m) curves share the plot (Fig. 1d)")
    p.set_defaults(run=_report)


def _tracker_options(args) -> TrackerOptions:
    return TrackerOptions(window=args.window, obs_weight_ratio=args.weights, components=args.components or None)


def _evaluate(args) -> int:
    model = MotionModel.load(args.model)
    results = []
    files = find_motion_files(args.mocap)
    for f in files:
        seq, _ = evaluate_sequence(
            model, f, _tracker_options(args), joints=args.joints, noise_px=args.noise_px, drop=args.drop,
            seed=args.seed, view=args.view, skeleton=args.skeleton, every=args.every, global_style=args.global_style,
            refinement=_refinement(args),
        )  # fmt: skip
        results.append(seq)
        print(f"{f.name}: {seq.frames} frames, 2D {seq.mean_2d_px:.2f} px, 3D {seq.mean_3d_mm:.1f} mm, "
              f"angle {seq.mean_angle_rad:.3f} rad, {seq.frames / seq.seconds:.0f} frames/s, "
              f"outside the model {100 * (seq.outside_model_fraction or 0.0):.0f} %"
              + (f", re-initialised at frames {seq.reinitialised[:10]}" if seq.reinitialised else ""))  # fmt: skip
        if args.output:
            out = Path(args.output)
            out.mkdir(parents=True, exist_ok=True)
            np.savez(out / f"{f.name.split('.')[0]}.npz", **seq.arrays)
    summary = aggregate(results)
    print(f"mean over {summary['frames']} frames: 2D {summary['mean_2d_px']:.2f} px, 3D {summary['mean_3d_mm']:.1f} mm, "
          f"angle {summary['mean_angle_rad']:.3f} rad, {summary['fps']:.0f} frames/s, "
          f"outside the model {100 * (summary['outside_model_fraction'] or 0.0):.0f} %")  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=2))
    return 0


def _refinement(args) -> RefineOptions | None:
    if args.online:
        return None
    return RefineOptions(residual_sd=None) if args.on_model else RefineOptions()


def _add_tracking_options(p) -> None:
    p.add_argument("--online", action="store_true",
                   help="the sliding-window tracker alone, without the whole-sequence refinement")  # fmt: skip
    p.add_argument("--on-model", action="store_true",
                   help="refine without joint-angle residuals: every pose stays on the motion model")  # fmt: skip
    p.add_argument("--window", type=int, default=3, help="frames per sliding window f")
    p.add_argument("--weights", type=float, default=1.0, help="observation / smoothness weight ratio")
    p.add_argument("--components", type=int, default=TrackerOptions().components,
                   help="eigen-motions the tracker uses (0: the model's m)")  # fmt: skip


def register_evaluate(sub) -> None:
    p = sub.add_parser("evaluate", help="the paper's synthetic protocol: project mocap, track, measure")
    p.add_argument("model")
    p.add_argument("mocap", nargs="+", help="BVH/AMC files or folders")
    _add_tracking_options(p)
    p.add_argument("--joints", choices=["all", "paper9"], default="all")
    p.add_argument("--noise-px", type=float, default=0.0)
    p.add_argument("--drop", type=float, default=0.0, help="fraction of 2D joints dropped at random")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--view", choices=["side", "front", "diagonal", "back"], default="side")
    p.add_argument("--skeleton", choices=["own", "model"], default="own", help="bone lengths used by the tracker")
    p.add_argument("--every", type=int, default=1, help="use every k-th frame")
    p.add_argument("--global", dest="global_style", action="store_true", help="refine with one style for the sequence")
    p.add_argument("--json")
    p.add_argument("--output", help="folder for per-sequence npz")
    p.set_defaults(run=_evaluate)


def _track(args) -> int:
    from ..evaluation.protocol import scale_skeleton
    from ..io.keypoints import read_keypoints
    from ..tracking import JointProjectionTerm, Tracker

    if args.frames and args.video:
        raise ValueError("give the video's frames either as --frames DIR or as --video FILE, not both")
    model = MotionModel.load(args.model)
    cam = read_camera(args.camera)
    kp = read_keypoints(args.keypoints, args.layout, image_size=(cam.width, cam.height))
    kp.check_image(cam.width, cam.height, args.keypoints)
    if kp.missing_frames:
        print(f"warning: {len(kp.missing_frames)} frames without a detection (first {kp.missing_frames[:5]}); "
              "tracked through by the motion model", file=sys.stderr)  # fmt: skip
    skel = model.skeleton
    if args.height:
        skel = scale_skeleton(skel, args.height / float(np.ptp(skel.rest_positions()[:, 1])))
    term = JointProjectionTerm(cam, kp.points, kp.joints, kp.confidence, huber_px=args.robust)
    tracker = Tracker(model, skel, _tracker_options(args))
    fps = args.fps
    if args.video:
        from ..io.video import video_info

        info = video_info(args.video)
        if (info["width"], info["height"]) != (cam.width, cam.height):
            print(f"warning: {args.video} is {info['width']}x{info['height']}, the camera {cam.width}x{cam.height}",
                  file=sys.stderr)  # fmt: skip
        if info["frames"] != len(kp.points):
            print(f"warning: {info['frames']} frames in {args.video} for {len(kp.points)} keypoint frames",
                  file=sys.stderr)  # fmt: skip
        fps = fps or info["fps"]
    fps = fps or 30.0
    result = tracker.track([term], len(kp.points), fps, progress=_progress("tracking"))
    if (refinement := _refinement(args)) is not None:
        result = refine(tracker, [term], result, refinement)
    outside = outside_model(tracker, [term], result, refinement=refinement)
    out = Path(args.output)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_bvh(result.motion(), out.with_suffix(".bvh"))
    np.savez(out.with_suffix(".npz"), alpha=result.alpha, mu=result.mu, g=result.g, joints3d=result.joints3d,
             joint_names=np.array(result.skeleton.names), cost=result.cost, reinitialised=np.array(result.reinitialised),
             outside_model=outside.outside_model)  # fmt: skip
    summary = {
        "frames": len(result.mu), "fps": fps, "layout": kp.layout, "missing_frames": kp.missing_frames,
        "reinitialised_frames": result.reinitialised, "mean_cost_px2": float(result.cost.mean()),
        "alpha": result.alpha.tolist(), "mu": result.mu.tolist(), "g": result.g.tolist(),
        "joints3d": result.joints3d.round(5).tolist(), "cost": result.cost.tolist(),
        "outside_model": outside.outside_model.tolist(), "outside_model_fraction": outside.outside_model_fraction,
    }  # fmt: skip
    if outside.outside_model_fraction > OUTSIDE_WARNING:
        print(f"warning: {100 * outside.outside_model_fraction:.0f} % of the frames look outside the {model.activity} "
              f"model ({_flagged_spans(outside.outside_model)}); do not trust the result there", file=sys.stderr)  # fmt: skip
    if "+" in model.activity:  # a multi-activity model: which activity, frame by frame
        segments = segment_labels(StyleClassifier.from_model(model, by="activity"), result.alpha, fps)
        summary["activity_segments"] = [{"activity": g.label, "start": g.start, "end": g.end} for g in segments]
        print("activity: " + ", ".join(f"{g.label} (frames {g.start}-{g.end - 1})" for g in segments))
    out.with_suffix(".json").write_text(json.dumps(summary))
    if args.overlay or args.frames or args.video:
        from ..viz.report import frame_images, overlay_frames, overlay_strip, overlay_video

        images: list[Path] | dict | None = frame_images(Path(args.frames)) if args.frames else None
        if images is not None and len(images) != len(result.mu):
            print(f"warning: {len(images)} frames in {args.frames} for {len(result.mu)} keypoint frames; "
                  "overlaying the first ones", file=sys.stderr)  # fmt: skip
        if args.video:
            video_out, kept = overlay_video(cam, result.joints3d, term.keypoints, result.skeleton.parents,
                                            Path(args.video), out.with_name(out.name + "_overlay.mp4"), fps,
                                            flagged=outside.outside_model)  # fmt: skip
            images = kept
            print(f"wrote {video_out}")
        overlay_strip(cam, result.joints3d, term.keypoints, result.skeleton.parents,
                      out.with_name(out.name + "_overlay.png"), images=images, flagged=outside.outside_model)  # fmt: skip
        if args.frames:
            overlay_frames(cam, result.joints3d, term.keypoints, result.skeleton.parents, images,
                           out.with_name(out.name + "_overlay"), flagged=outside.outside_model)  # fmt: skip
    print(f"tracked {len(result.mu)} frames; mean cost {result.cost.mean():.2f} px^2 per frame"
          + (f"; windows re-initialised at frames {result.reinitialised[:10]}" if result.reinitialised else ""))  # fmt: skip
    print(f"wrote {out.with_suffix('.bvh')}, {out.with_suffix('.npz')}, {out.with_suffix('.json')}")
    return 0


def _flagged_spans(flags, limit: int = 5) -> str:
    """``frames 3-20, 41-60`` for the runs of True in ``flags``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(flags, int), [0]])))
    spans = [f"{a}-{b - 1}" for a, b in zip(edges[::2], edges[1::2], strict=True)]
    return "frames " + ", ".join(spans[:limit]) + (", ..." if len(spans) > limit else "")


def register_track(sub) -> None:
    p = sub.add_parser("track", help="track 2D keypoints (COCO-17, OpenPose BODY_25, MediaPipe-33) in 3D")
    p.add_argument("model")
    p.add_argument("--keypoints", required=True, help="keypoint JSON file (or folder of OpenPose JSON)")
    p.add_argument("--camera", required=True, help="camera file (.json, OpenCV .yml, .toml rig)")
    p.add_argument("-o", "--output", required=True, help="output path prefix")
    p.add_argument("--layout", choices=["coco17", "body25", "mediapipe33"])
    p.add_argument("--fps", type=float, help="frame rate of the keypoints (default: the video's, else 30)")
    p.add_argument("--height", type=float, help="subject height (m) to scale the model's skeleton")
    p.add_argument("--robust", type=float, default=None, metavar="PX", help="Huber loss threshold (pixels)")
    p.add_argument("--overlay", action="store_true", help="also write an overlay strip PNG")
    p.add_argument("--frames", help="folder of the video's frames (.png/.jpg): overlay drawn on them, one PNG each")
    p.add_argument("--video", help="the video file (.mp4, .avi, ...): overlay drawn on its frames, written as a video "
                   "(needs the 'video' extra)")  # fmt: skip
    _add_tracking_options(p)
    p.set_defaults(run=_track)


def _recognise(args) -> int:
    from ..cycles import CycleDetectionError, detect_cycles, detect_swing
    from ..models import normalise, prepare_trial
    from ..recognition import StyleClassifier

    model = MotionModel.load(args.model)
    clf = StyleClassifier.from_model(model, args.by)
    rows = []
    for f in find_motion_files(args.mocap):
        if args.tracked:
            seq, res = evaluate_sequence(model, f, every=args.every, global_style=True)
            alphas = [res.alpha[0]]
            how = f"tracked from 2D ({seq.mean_3d_mm:.0f} mm 3D error), one style for the sequence"
        else:
            canon = prepare_trial(f, native=not model.canonical).motion
            try:
                cuts = detect_cycles(canon) if model.cyclic else [detect_swing(canon)]
            except CycleDetectionError as exc:
                print(f"{f.name}: skipped ({exc})", file=sys.stderr)
                continue
            alphas = [model.pca.project(normalise(canon, c, model.key_phases, model.n_samples, model.cyclic)[0])
                      for c in cuts]  # fmt: skip
            how = f"{len(cuts)} motion(s) projected onto the model"
        preds = [clf.predict(a) for a in alphas]
        votes: dict[str, int] = {}
        for p in preds:
            votes[p.label] = votes.get(p.label, 0) + 1
        label = max(votes, key=lambda k: (votes[k], -min(p.distance for p in preds if p.label == k)))
        ranking = preds[0].ranking[:3]
        rows.append({"path": str(f), "predicted": label, "votes": votes, "ranking": ranking})
        print(f"{f.name}: {args.by} {label} ({how}; nearest: "
              + ", ".join(f"{lab} {d:.2f}" for lab, d in ranking) + ")")  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


def register_recognise(sub) -> None:
    p = sub.add_parser("recognise", help="who (or which activity) a motion is, by nearest style")
    p.add_argument("model")
    p.add_argument("mocap", nargs="+")
    p.add_argument("--by", choices=["subject", "activity"], default="subject")
    p.add_argument("--tracked", action="store_true", help="track the 2D projections first (global style)")
    p.add_argument("--every", type=int, default=1)
    p.add_argument("--json")
    p.set_defaults(run=_recognise)


def _bench(args) -> int:
    from ..baselines import ParticleOptions
    from ..evaluation.bench import run_bench

    if args.model:
        model = MotionModel.load(args.model)
    else:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model, _ = learn([t.path for t in data.select("walk") if t.subject not in {"35", "10"}], "walk")
    paths = [Path(p) for p in args.mocap] if args.mocap else [data.trial("35_01").path, data.trial("07_01").path]
    result = run_bench(
        model, paths, every=args.every, seed=args.seed,
        condensation=ParticleOptions(particles=args.particles, layers=1),
        annealed=ParticleOptions(particles=args.annealed_particles, layers=args.layers),
        noise_px=args.noise_px, drop=args.drop, options=_tracker_options(args),
    )  # fmt: skip
    lm = result["methods"]["lm"]
    print(f"{len(paths)} sequences, every {args.every}. frame(s); same model, likelihood and initialisation")
    print(f"{'method':16s}{'frames/s':>12s}{'3D mm':>10s}{'2D px':>9s}{'fps ratio LM/method':>22s}")
    for name, r in result["methods"].items():
        print(f"{name:16s}{r['fps']:12.1f}{r['mean_3d_mm']:10.1f}{r['mean_2d_px']:9.2f}{lm['fps'] / r['fps']:22.1f}")
    print(f"speed-up of LM over the annealed particle filter: {result['speedup_vs_annealed_pf']:.1f}x")
    print(f"LM tracking alone (without its start search): {result['lm_track_only_fps']:.0f} frames/s")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2))
    return 0


def register_bench(sub) -> None:
    p = sub.add_parser("bench", help="LM tracker vs no-prior and particle-filter baselines, one process")
    p.add_argument("mocap", nargs="*", help="sequences (default: bundled 35_01 held out, 07_01 training)")
    p.add_argument("--model", help="model file (default: learn the walk model from the bundled data)")
    p.add_argument("--every", type=int, default=4, help="use every k-th frame (default 4: 30 fps)")
    p.add_argument("--particles", type=int, default=2000, help="Condensation particles")
    p.add_argument("--annealed-particles", type=int, default=500)
    p.add_argument("--layers", type=int, default=5, help="annealing layers")
    p.add_argument("--noise-px", type=float, default=0.0)
    p.add_argument("--drop", type=float, default=0.0)
    _add_tracking_options(p)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json")
    p.set_defaults(run=_bench)


def _demo(args) -> int:
    from ..viz.report import model_report, overlay_strip

    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    held_out = {"35", "10"}
    train = [t.path for t in data.select("walk") if t.subject not in held_out]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, rep = learn(train, "walk", progress=_progress("learning walk model"))
    model.save(out / "walk_model.npz")
    print(f"walk model: {len(rep.segments)} cycles of subjects {sorted({g.subject for g in rep.segments})}, "
          f"m={model.n_components}, Q(m)={model.pca.q(model.n_components):.3f}, learned in {rep.seconds:.1f} s")  # fmt: skip
    test = data.trial(args.trial)
    online, _ = evaluate_sequence(model, test.path, TrackerOptions(window=3), every=args.every, refinement=None)
    seq, result = evaluate_sequence(model, test.path, TrackerOptions(window=3), every=args.every)
    print(f"tracked held-out walk {test.name} (subject {test.subject}) from its 2D joint projections "
          f"at {seq.fps:g} fps (every {args.every}. mocap frame), {seq.frames} frames:")  # fmt: skip
    for label, r in (("sliding window (online)", online), ("+ whole-sequence refinement", seq)):
        print(f"  {label:28s} 2D {r.mean_2d_px:.2f} px, 3D {r.mean_3d_mm:.1f} mm, "
              f"joint angle {r.mean_angle_rad:.3f} rad; {r.frames / r.seconds:.0f} frames/s")  # fmt: skip
    write_bvh(result.motion(), out / f"{test.name}_tracked.bvh")
    cam = eval_camera(seq)
    overlay_strip(cam, result.joints3d, cam.project(seq.arrays["joints3d_true"]), result.skeleton.parents,
                  out / f"{test.name}_overlay.png")  # fmt: skip
    model_report(model, out / "report")
    print(
        f"wrote {out}/ (tracked BVH, overlay strip, model and report figures) in {time.perf_counter() - started:.1f} s"
    )
    print(data.CREDIT)
    return 0


def eval_camera(seq) -> Camera:
    d = json.loads(str(seq.arrays["camera"]))
    return Camera(np.array(d["K"]), np.array(d["R"]), np.array(d["t"]), d["width"], d["height"])


def register_demo(sub) -> None:
    p = sub.add_parser("demo", help="learn a walk model from the bundled data and track a held-out walk")
    p.add_argument("-o", "--output", default="eigenmotion-demo")
    p.add_argument("--trial", default="35_01", help="bundled held-out walk to track")
    p.add_argument("--every", type=int, default=4, help="track every k-th mocap frame (4: 30 fps, as video)")
    p.set_defaults(run=_demo)


REGISTRY = [
    register_info, register_learn, register_sample, register_report, register_track, register_evaluate,
    register_recognise, register_bench, register_demo,
]  # fmt: skip
