"""``eigenmotion detect``: a person's 2D keypoints from a video (or a folder of frames), and the
detection stage of ``eigenmotion track --video`` when no keypoints are given."""

from __future__ import annotations

from pathlib import Path


def _run_detection(source: str, fps: float | None, max_jump: float, min_detection: float, label: str = "detecting"):
    from ..detect import FollowOptions, detect_pose
    from .commands import _progress

    det = detect_pose(
        source, fps=fps, follow=FollowOptions(max_jump=max_jump), progress=_progress(label), min_detection=min_detection
    )
    print(det.summary())
    print(f"{det.ms_per_frame:.0f} ms per frame in the detector ({det.image_size[0]}x{det.image_size[1]})")
    return det


def _detect(args) -> int:
    det = _run_detection(args.source, args.fps, args.max_jump, args.min_confidence)
    out = det.write(args.output)
    w, h = det.image_size
    rate = f" --fps {det.fps:g}" if det.fps else ""
    print(
        f"wrote {out} (mediapipe33 layout, {det.frames} frames of {w}x{h}; "
        f"track it with --keypoints {out}{rate} and a camera of that image size)"
    )
    return 0


def keypoints_for_track(args, path: Path) -> str:
    """``track --video FILE`` without ``--keypoints``: detect on the video, write the keypoints
    to ``path`` (``track`` plans it beside its results, ``<output>_keypoints.json``), and return it."""
    if not args.video:
        raise ValueError("give the keypoints (--keypoints KP.json), or a video to detect them on (--video FILE)")
    det = _run_detection(args.video, args.fps, 0.2, 0.5)
    return str(det.write(path))


def register_detect(sub) -> None:
    p = sub.add_parser("detect", help="detect one person's 2D keypoints in a video or a folder of frames (MediaPipe)")
    p.add_argument("source", help="video file (.mp4, .avi, ...) or folder of frames (.png / .jpg, in name order)")
    p.add_argument("-o", "--output", required=True, help="keypoint JSON to write (MediaPipe-33 layout)")
    p.add_argument("--fps", type=float, help="frame rate (default: the video's; 30 for a folder of frames)")
    p.add_argument(
        "--max-jump",
        type=float,
        default=0.2,
        metavar="SIZES",
        help="reject a detection whose landmarks move more than this many body sizes from the last "
        "accepted one (plus 3 body sizes per second elapsed; default 0.2)",
    )
    p.add_argument("--min-confidence", type=float, default=0.5, help="MediaPipe's person detection confidence")
    p.set_defaults(run=_detect)
