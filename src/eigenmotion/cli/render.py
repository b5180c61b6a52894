"""``eigenmotion render``: a mocap file filmed on the canonical body by a camera — frames,
silhouettes, the empty background, the truth — for testing image cues or a detector."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..io import load_motion, read_camera, write_camera
from . import checks
from .checks import UsageError
from .outputs import Outputs, describe
from .progress import bar as _progress


def _stale(folder: Path, names: set[str]) -> int:
    """Files of an existing ``folder`` that this run will not replace."""
    if not folder.is_dir():
        return 0
    return sum(1 for f in folder.iterdir() if f.is_file() and f.name not in names)


def _render(args) -> int:
    checks.require("PIL", "render (PNG frames)")
    if args.video:
        checks.require("av", "--video")
    if args.fps is not None and not args.video:
        raise UsageError("--fps: the frame rate of the video: give --video too")
    from ..io.images import write_png
    from ..render import CameraViewError, Renderer, RenderOptions, body_volume_for, joints_in_image, mocap_scene
    from ..render.scene import leading_rest_frames

    mocap = checks.existing_file(args.mocap, "MOCAP")
    camera = None
    if args.camera:
        camera = read_camera(checks.existing_file(args.camera, "--camera"))
    motion = load_motion(mocap)
    start, stop = args.frames or (0, None)
    if start >= len(motion) or (stop is not None and stop > len(motion)):
        text = f"{start}:{'' if stop is None else stop}"
        raise UsageError(f"--frames {text}: {mocap.name} has {len(motion)} frames (0:{len(motion)})")
    notes = []  # said at the end, with the result (an interrupted run says only that)
    rest = leading_rest_frames(motion)
    if rest > start:
        if stop is not None and rest >= stop:
            raise UsageError(
                f"--frames {start}:{stop}: frames 0-{rest - 1} of {mocap.name} are the rest pose that starts the "
                "capture; choose later frames"
            )
        notes.append(
            f"note: frames {start}-{rest - 1} of {mocap.name} are the rest pose that starts the capture: left out"
        )
    started = time.perf_counter()
    with Outputs(inputs=[mocap, args.camera]) as out:
        folder = out.folder(args.output, "-o/--output")
        video = out.file(args.video, "--video") if args.video else None
        try:
            scene = mocap_scene(motion, camera, start, stop, args.every)
        except CameraViewError as exc:
            raise UsageError(f"--camera {args.camera}: {exc}" if args.camera else str(exc)) from None
        cam, canon = scene.camera, scene.motion
        n = len(canon)
        if camera is None:
            notes.append(
                f"note: no --camera: the synthetic protocol's virtual {cam.width}x{cam.height} camera "
                f"(focal {cam.K[0, 0]:g} px), placed to see every rendered frame with the root centred "
                f"at mid-sequence; written as {Path(args.output) / 'camera.json'}"
            )
        elif scene.camera_placed:
            notes.append(
                f"note: {args.camera} has no pose (only intrinsics): placed as the synthetic protocol's "
                "virtual camera, seeing every rendered frame"
            )
        names = {f"{t:06d}.png" for t in range(n)}
        for sub in ("frames", "masks"):
            if stale := _stale(Path(args.output) / sub, names):
                notes.append(f"warning: {Path(args.output) / sub}/ held {stale} other files from before; they stay")
        volume = body_volume_for(canon, girth=args.girth)
        options = RenderOptions(noise=args.noise, blur=args.blur, seed=args.seed)
        renderer = Renderer(cam, volume, options)
        write_png(folder / "background.png", renderer.background_image)
        (folder / "frames").mkdir()
        (folder / "masks").mkdir()
        j = canon.skeleton.n_joints
        joints3d, joints2d = np.empty((n, j, 3)), np.empty((n, j, 2))
        depth = labels = None
        if args.depth:  # on disk while rendering: a long sequence's depth need not fit in memory
            depth = np.lib.format.open_memmap(folder / ".depth.npy", "w+", np.float32, (n, cam.height, cam.width))
            labels = np.lib.format.open_memmap(folder / ".labels.npy", "w+", np.int16, (n, cam.height, cam.width))
        report = _progress("rendering")
        report(0, n)

        def rendered():
            for chunk in renderer.frames(canon):
                part = slice(chunk.first, chunk.first + len(chunk))
                for i in range(len(chunk)):
                    t = chunk.first + i
                    write_png(folder / "frames" / f"{t:06d}.png", chunk.images[i])
                    write_png(folder / "masks" / f"{t:06d}.png", chunk.masks[i])
                    yield chunk.images[i]
                joints3d[part], joints2d[part] = chunk.joints3d, chunk.joints2d
                if depth is not None and labels is not None:
                    depth[part], labels[part] = chunk.depth, chunk.labels
                report(part.stop, n)

        if video is not None:
            from ..io.video import write_video

            write_video(rendered(), video, args.fps or canon.fps)
        else:
            for _ in rendered():
                pass
        seconds = time.perf_counter() - started
        truth: dict[str, Any] = {
            "joints3d": joints3d,
            "joints2d": joints2d,
            "joint_names": np.array(canon.skeleton.names),
            "joints3d_mocap": scene.joints3d_mocap,
            "frames": scene.frames,
            "fps": np.array(canon.fps),
            "camera": np.array(json.dumps(cam.to_dict())),
            "part_names": np.array(volume.names),
            "settings": np.array(
                json.dumps({"girth": args.girth, "noise": args.noise, "blur": args.blur, "seed": args.seed})
            ),
        }
        if depth is not None and labels is not None:
            truth["depth"], truth["labels"] = depth, labels
        np.savez_compressed(folder / "truth.npz", **truth)
        if depth is not None:
            del truth["depth"], truth["labels"], depth, labels
            (folder / ".depth.npy").unlink()
            (folder / ".labels.npy").unlink()
        write_camera(folder / "camera.json", cam)
        outside = ~np.all(joints_in_image(cam, joints3d), axis=1)
        written = out.commit()
    if outside.any():
        notes.append(
            f"warning: in {int(outside.sum())} of {n} frames some joints are outside the image "
            f"(first: frame {int(np.flatnonzero(outside)[0])})"
        )
    for note in notes:
        print(note, file=sys.stderr)
    print(
        f"rendered {n} frames of {cam.width}x{cam.height} from {mocap.name} (its frames {scene.frames[0]}-"
        f"{scene.frames[-1]}, every {args.every}; {canon.fps:g} fps) in {seconds:.1f} s"
    )
    print("\n".join(describe(written)))
    return 0


def register_render(sub) -> None:
    p = sub.add_parser("render", help="film a mocap file on the canonical body: frames, masks, background, truth (PNG)")
    p.add_argument("mocap", help="BVH or AMC file (an AMC finds its ASF beside it)")
    p.add_argument(
        "--camera",
        metavar="CAM",
        help="camera file (.json, OpenCV .yml, .toml rig) in the mocap's world (metres, Y up); with only K it is "
        "placed as the protocol's camera; default: the synthetic protocol's virtual 640x480 camera",
    )
    p.add_argument("-o", "--output", required=True, type=checks.output_path, metavar="DIR", help="folder to write")
    p.add_argument(
        "--video",
        metavar="OUT.mp4",
        type=checks.output_path,
        help="also write the frames as a video (.mp4; the 'video' extra)",
    )
    p.add_argument(
        "--fps", metavar="F", type=checks.positive_float, help="the video's frame rate (default: the rendered frames')"
    )
    p.add_argument(
        "--every", metavar="K", type=checks.positive_int, default=1, help="render every k-th mocap frame (>= 1)"
    )
    p.add_argument("--frames", type=checks.frame_range, metavar="A:B", help="the file's frames A to B-1 only")
    p.add_argument(
        "--girth",
        metavar="G",
        type=checks.positive_float,
        default=1.0,
        help="the body's thickness, times the default (> 0)",
    )
    p.add_argument(
        "--noise",
        metavar="SIGMA",
        type=checks.non_negative_float,
        default=2.0,
        help="sensor noise sd, grey levels 0-255 (>= 0)",
    )
    p.add_argument(
        "--blur", metavar="PX", type=checks.non_negative_float, default=0.0, help="Gaussian blur sd, pixels (>= 0)"
    )
    p.add_argument(
        "--seed",
        metavar="N",
        type=checks.non_negative_int,
        default=0,
        help="chooses background, colours, textures and noise",
    )
    p.add_argument("--depth", action="store_true", help="also store per-pixel depth and part labels in truth.npz")
    p.set_defaults(run=_render)
