"""Video files: decode a video's frames, and encode overlay frames into a video.

Both go through PyAV (FFmpeg's libraries, shipped in its wheels), the optional ``video``
extra: ``pip install 'eigenmotion[video]'``. Frames are RGB ``uint8`` arrays (H, W, 3),
decoded one at a time, so a long video never has to fit in memory.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError

VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg")


def _av() -> ModuleType:
    try:
        import av
    except ImportError as exc:
        raise RuntimeError("reading and writing video needs PyAV: pip install 'eigenmotion[video]'") from exc
    return av


def _open(path: str | Path):
    av = _av()
    path = Path(path)
    if not path.is_file():
        raise MotionFileError(f"{path}: no such video file")
    try:
        container = av.open(str(path))
    except (av.error.FFmpegError, ValueError) as exc:
        raise MotionFileError(f"{path}: not a readable video ({exc})") from exc
    if not container.streams.video:
        container.close()
        raise MotionFileError(f"{path}: has no video stream")
    return container


def video_info(path: str | Path) -> dict:
    """Frame size, frame rate and frame count (counted by decoding when the header has none)."""
    with _open(path) as container:
        stream = container.streams.video[0]
        rate = float(stream.average_rate) if stream.average_rate else 0.0
        frames = int(stream.frames)
        width, height = stream.codec_context.width, stream.codec_context.height
        if frames <= 0:
            frames = sum(1 for _ in container.decode(video=0))
    return {"width": width, "height": height, "fps": rate, "frames": frames}


def read_video_frames(path: str | Path) -> Iterator[NDArray[np.uint8]]:
    """Decode the frames of a video file in order, RGB (H, W, 3) uint8."""
    container = _open(path)
    av = _av()
    try:
        for frame in container.decode(video=0):
            yield frame.to_ndarray(format="rgb24")
    except av.error.FFmpegError as exc:
        raise MotionFileError(f"{path}: video decoding failed ({exc})") from exc
    finally:
        container.close()


def write_video(frames, path: str | Path, fps: float) -> Path:
    """Encode RGB uint8 frames (an iterable of (H, W, 3) arrays) as an H.264 MP4 (MPEG-4 when the
    FFmpeg build has no H.264 encoder). Written to a temporary file first, then renamed."""
    av = _av()
    path = Path(path)
    tmp = path.with_name(path.name + ".part" + path.suffix)
    container = av.open(str(tmp), "w")
    stream = None
    try:
        for image in frames:
            image = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
            if stream is None:
                try:
                    stream = container.add_stream("libx264", rate=round(fps))
                except (av.error.FFmpegError, ValueError):
                    stream = container.add_stream("mpeg4", rate=round(fps))
                # yuv420p needs even sizes
                stream.width, stream.height = image.shape[1] // 2 * 2, image.shape[0] // 2 * 2
                stream.pix_fmt = "yuv420p"
            frame = av.VideoFrame.from_ndarray(image[: stream.height, : stream.width], format="rgb24")
            for packet in stream.encode(frame):
                container.mux(packet)
        if stream is None:
            raise ValueError(f"{path}: no frames to write")
        for packet in stream.encode():
            container.mux(packet)
    except BaseException:
        container.close()
        tmp.unlink(missing_ok=True)
        raise
    container.close()
    tmp.replace(path)
    return path
