"""What ``eigenmotion track`` reads of the images themselves: foreground masks, from a folder of
mask images (``--masks DIR``) or by subtracting an image of the empty scene (``--background
IMG``) from the frames (``--frames DIR`` or ``--video FILE``); they become a silhouette term."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError
from .checks import UsageError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def _image_files(folder: Path, option: str) -> list[Path]:
    if not folder.is_dir():
        raise UsageError(f"{option}: {folder}: no such folder")
    files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        raise UsageError(f"{option}: {folder}: no .png/.jpg images in it")
    return files


def _fit_count(stack: list, n_frames: int, what: str) -> list:
    if len(stack) < n_frames:
        raise UsageError(f"{what}: {len(stack)} images for {n_frames} keypoint frames")
    if len(stack) > n_frames:
        print(f"warning: {what}: {len(stack)} images for {n_frames} keypoint frames; using the first", file=sys.stderr)
    return stack[:n_frames]


def read_masks(args, n_frames: int, size: tuple[int, int]) -> NDArray | None:
    """(T, H, W) bool masks the user gave (``--masks``) or that background subtraction finds
    (``--background`` with ``--frames``/``--video``); None when neither is asked for."""
    from ..io.images import read_png

    width, height = size
    if args.masks:
        masks = []
        for path in _fit_count(_image_files(Path(args.masks), "--masks"), n_frames, f"--masks {args.masks}"):
            image = read_png(path)
            if image.shape[:2] != (height, width):
                raise MotionFileError(f"a {image.shape[1]}x{image.shape[0]} mask for a {width}x{height} camera", path)
            masks.append((image if image.ndim == 2 else image.max(-1)) > 127)
        return np.array(masks)
    if not args.background:
        return None
    from ..images import masks_from_background

    if not Path(args.background).is_file():
        raise UsageError(f"--background: {args.background}: no such file")
    background = read_png(args.background)
    if background.ndim == 2:
        background = np.repeat(background[..., None], 3, axis=-1)
    if background.shape[:2] != (height, width):
        raise MotionFileError(
            f"a {background.shape[1]}x{background.shape[0]} image for a {width}x{height} camera", args.background
        )
    if args.frames:
        frames = [read_png(p) for p in _fit_count(_image_files(Path(args.frames), "--frames"), n_frames, "--frames")]
    elif args.video:
        from ..io.video import read_video_frames

        frames = []
        for frame in read_video_frames(args.video):
            frames.append(frame)
            if len(frames) == n_frames:
                break
        frames = _fit_count(frames, n_frames, f"--video {args.video}")
    else:
        raise UsageError("--background needs the frames it is subtracted from: --frames DIR or --video FILE")
    frames = [np.repeat(f[..., None], 3, axis=-1) if f.ndim == 2 else f[..., :3] for f in frames]
    for f in frames:
        if f.shape != background.shape:
            raise UsageError(
                f"--background {args.background}: {background.shape[1]}x{background.shape[0]} but the "
                f"frames are {f.shape[1]}x{f.shape[0]}"
            )
    return masks_from_background(np.array(frames), background)
