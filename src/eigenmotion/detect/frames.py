"""The frames a detector runs on: a video file, or a folder of frames (PNG / JPEG, in name order).

Both are decoded by PyAV (the ``video`` extra; the ``detect`` extra includes it), one frame at a
time, as RGB ``uint8`` arrays (H, W, 3).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


class MissingExtraError(MotionFileError):
    """An optional dependency (an extra of the package) is not installed; the message says how to install it."""


def require_av():
    try:
        import av
    except ImportError as exc:
        raise MissingExtraError("decoding video needs PyAV: pip install 'eigenmotion[detect]'") from exc
    return av


@dataclass(frozen=True)
class FrameSource:
    """A video file or a folder of frames.

    Attributes
    ----------
    path : the video file or the folder
    frames : number of frames (a video's header count, or counted by decoding)
    fps : frame rate, or None for a folder of frames
    width, height : size of the first frame, pixels
    files : the image files of a folder (empty for a video)
    """

    path: Path
    frames: int
    fps: float | None
    width: int
    height: int
    files: tuple[Path, ...] = ()

    @property
    def is_video(self) -> bool:
        return not self.files

    def __iter__(self) -> Iterator[NDArray[np.uint8]]:
        if self.is_video:
            from ..io.video import read_video_frames

            yield from read_video_frames(self.path)
            return
        for f in self.files:
            image = read_image(f)
            if image.shape[:2] != (self.height, self.width):
                raise MotionFileError(
                    f"{image.shape[1]} x {image.shape[0]} pixels, the first frame is {self.width} x {self.height}", f
                )
            yield image


def read_image(path: str | Path) -> NDArray[np.uint8]:
    """One PNG / JPEG image as RGB uint8 (H, W, 3)."""
    av = require_av()
    try:
        with av.open(str(path)) as container:
            for frame in container.decode(video=0):
                return frame.to_ndarray(format="rgb24")
    except (av.error.FFmpegError, ValueError) as exc:
        raise MotionFileError(f"not a readable image ({exc})", path) from exc
    raise MotionFileError("image holds no picture", path)


def open_frames(source: str | Path, fps: float | None = None) -> FrameSource:
    """A video file or a folder of frames to detect on; ``fps`` overrides the video's own rate."""
    p = Path(source)
    require_av()
    if p.is_dir():
        files = tuple(sorted(f for f in p.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES))
        if not files:
            raise MotionFileError(f"folder holds no {' / '.join(IMAGE_SUFFIXES)} frames", p)
        first = read_image(files[0])
        return FrameSource(p, len(files), fps, first.shape[1], first.shape[0], files)
    if not p.exists():
        raise MotionFileError("no such video file or folder of frames", p)
    from ..io.video import video_info

    info = video_info(p)
    if info["frames"] <= 0:
        raise MotionFileError("video holds no frames", p)
    return FrameSource(p, int(info["frames"]), fps or (info["fps"] or None), int(info["width"]), int(info["height"]))
