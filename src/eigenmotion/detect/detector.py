"""Run a pose estimator over a video (or a folder of frames) and write a MediaPipe-33 keypoint file.

The estimator is anything with ``estimate(image) -> (33, 3 or 4) array or None`` (normalised x,
y, optionally z, then visibility, in MediaPipe Pose's landmark order) and ``close()``; the
default is :class:`~eigenmotion.detect.mediapipe_pose.MediaPipePose`. Everything else here —
cleaning the landmarks, following one person, the file — is plain numpy and is tested with
synthetic landmarks.

The file is what :func:`eigenmotion.io.read_keypoints` reads as ``mediapipe33``: a JSON list
with one entry per frame, ``{"frame": t, "image_size": [w, h], "landmarks": [{"x", "y", "z",
"visibility"} x 33]}``, ``"landmarks": []`` where no person was accepted.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError
from .follow import MEDIAPIPE_MIRROR, FollowOptions, PersonFollower
from .frames import FrameSource, open_frames

N_LANDMARKS = 33
OFF_IMAGE = 0.25  # landmarks further than this (fraction of the image) outside it are dropped


class PoseEstimator(Protocol):
    def estimate(self, image: NDArray[np.uint8]) -> NDArray | None: ...

    def close(self) -> None: ...


def clean_landmarks(raw, where: str = "") -> NDArray:
    """A detector's landmarks as a finite (33, 4) array of x, y, z, visibility.

    ``raw`` is (33, 3) (x, y, visibility) or (33, 4) (x, y, z, visibility), x and y normalised
    to the image. Visibility is clipped to [0, 1]; a landmark with a non-finite coordinate, or
    more than a quarter of the image outside it (a detector's guess at an unseen limb), gets
    visibility 0, which the keypoint reader takes as "not detected".
    """
    a = np.asarray(raw, dtype=float)
    if a.ndim != 2 or a.shape[0] != N_LANDMARKS or a.shape[1] not in (3, 4):
        raise ValueError(f"{where}pose estimator returned shape {a.shape}, expected ({N_LANDMARKS}, 3 or 4)")
    if a.shape[1] == 3:
        a = np.column_stack([a[:, :2], np.zeros(N_LANDMARKS), a[:, 2]])
    out = a.copy()
    bad = ~np.isfinite(out[:, :2]).all(axis=1)
    off = (out[:, :2] < -OFF_IMAGE).any(axis=1) | (out[:, :2] > 1 + OFF_IMAGE).any(axis=1)
    out[:, 2] = np.where(np.isfinite(out[:, 2]), out[:, 2], 0.0)
    out[:, 3] = np.clip(np.where(np.isfinite(out[:, 3]), out[:, 3], 0.0), 0.0, 1.0)
    out[bad, :3] = 0.0
    out[bad | off, 3] = 0.0
    return out


@dataclass
class Detections:
    """One person's landmarks, frame by frame.

    Attributes
    ----------
    landmarks : per frame, a (33, 4) array (normalised x, y, z, visibility) or None
    image_size : (width, height) of the frames, pixels
    fps : frame rate of the source, or None (a folder of frames)
    source : the video or folder detected on
    rejected_frames : frames whose detection was dropped for jumping away from the person followed
    swapped_frames : frames whose left and right labels were exchanged back (a flipped detection)
    seconds : time spent in the estimator
    """

    landmarks: list[NDArray | None]
    image_size: tuple[int, int]
    fps: float | None = None
    source: str = ""
    rejected_frames: list[int] = field(default_factory=list)
    swapped_frames: list[int] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def frames(self) -> int:
        return len(self.landmarks)

    @property
    def missing_frames(self) -> list[int]:
        """Frames without an accepted detection (no detection, or rejected)."""
        return [t for t, lm in enumerate(self.landmarks) if lm is None]

    @property
    def detected(self) -> int:
        return self.frames - len(self.missing_frames)

    @property
    def rate(self) -> float:
        """Fraction of frames with an accepted detection."""
        return self.detected / self.frames if self.frames else 0.0

    @property
    def ms_per_frame(self) -> float:
        return 1000 * self.seconds / max(self.frames, 1)

    def pixels(self) -> tuple[NDArray, NDArray]:
        """(T, 33, 2) pixel coordinates (NaN where missing) and (T, 33) visibilities."""
        w, h = self.image_size
        pts = np.full((self.frames, N_LANDMARKS, 2), np.nan)
        vis = np.zeros((self.frames, N_LANDMARKS))
        for t, lm in enumerate(self.landmarks):
            if lm is not None:
                pts[t] = lm[:, :2] * (w, h)
                vis[t] = lm[:, 3]
        pts[vis <= 0] = np.nan
        return pts, vis

    def to_json(self) -> list[dict]:
        w, h = self.image_size
        frames = []
        for t, lm in enumerate(self.landmarks):
            entry: dict = {"frame": t, "image_size": [w, h], "landmarks": []}
            if lm is not None:
                entry["landmarks"] = [
                    {
                        "x": round(float(x), 5),
                        "y": round(float(y), 5),
                        "z": round(float(z), 5),
                        "visibility": round(float(v), 4),
                    }
                    for x, y, z, v in lm
                ]
            frames.append(entry)
        return frames

    def write(self, path: str | Path) -> Path:
        """Write the keypoint file (a temporary file first, then renamed). Refuses to write a
        file with no detection at all: it would look like a result and hold none."""
        path = Path(path)
        if self.detected == 0:
            raise MotionFileError(
                f"no person detected in any of its {self.frames} frames; nothing written", self.source
            )
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".part")
        try:
            tmp.write_text(json.dumps(self.to_json(), separators=(",", ":")))
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
        return path

    def summary(self) -> str:
        """One line: detection rate, and which frames have none."""
        missing = self.missing_frames
        text = f"detected a person in {self.detected}/{self.frames} frames ({100 * self.rate:.1f} %)"
        if missing:
            text += f"; no detection in frames {_ranges(missing)}"
        if self.rejected_frames:
            text += f" (of which rejected as jumps: {_ranges(self.rejected_frames)})"
        if self.swapped_frames:
            text += f"; left and right swapped back in frames {_ranges(self.swapped_frames)}"
        return text


def _ranges(frames: list[int], limit: int = 12) -> str:
    """[3, 4, 5, 9] -> '3-5, 9' (at most ``limit`` ranges, then how many more frames)."""
    runs: list[list[int]] = []
    for t in frames:
        if runs and t == runs[-1][1] + 1:
            runs[-1][1] = t
        else:
            runs.append([t, t])
    text = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs[:limit])
    if len(runs) > limit:
        text += f" and {sum(b - a + 1 for a, b in runs[limit:])} more"
    return text


def detect_frames(
    frames,
    image_size: tuple[int, int],
    estimator: PoseEstimator,
    *,
    fps: float | None = None,
    follow: FollowOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
    total: int | None = None,
    source: str = "",
) -> Detections:
    """Run ``estimator`` on each RGB frame of ``frames`` (an iterable) and follow one person."""
    w, h = image_size
    follower = PersonFollower(fps or 30.0, follow, MEDIAPIPE_MIRROR)
    landmarks: list[NDArray | None] = []
    rejected: list[int] = []
    swapped: list[int] = []
    seconds = 0.0
    total = total or 0
    for t, image in enumerate(frames):
        start = time.perf_counter()
        try:
            raw = estimator.estimate(image)
        except (RuntimeError, ValueError) as exc:
            raise MotionFileError(f"frame {t}: pose estimator failed ({exc})", source or None) from exc
        seconds += time.perf_counter() - start
        lm = None if raw is None else clean_landmarks(raw, f"frame {t}: ")
        if lm is not None:
            decision = follower.offer(t, lm[:, :2] * (w, h), lm[:, 3])
            if not decision.accepted:
                rejected.append(t)
                lm = None
            elif decision.swapped:
                swapped.append(t)
                lm = lm[list(MEDIAPIPE_MIRROR)]
        landmarks.append(lm)
        if progress is not None:
            progress(t + 1, max(total, t + 1))
    if progress is not None and total and len(landmarks) < total:
        progress(len(landmarks), len(landmarks))  # the header over-counted: close the bar
    return Detections(landmarks, (w, h), fps, source, rejected, swapped, seconds)


def detect_pose(
    source: str | Path | FrameSource,
    estimator: PoseEstimator | None = None,
    *,
    fps: float | None = None,
    follow: FollowOptions | None = None,
    progress: Callable[[int, int], None] | None = None,
    min_detection: float = 0.5,
) -> Detections:
    """Detect one person in every frame of a video file or a folder of frames.

    ``estimator`` defaults to MediaPipe Pose in video mode (the ``detect`` extra); ``fps``
    overrides the video's rate (a folder of frames has none; following then assumes 30).
    """
    frames = source if isinstance(source, FrameSource) else open_frames(source, fps)
    own = estimator is None
    if estimator is None:
        from .mediapipe_pose import MediaPipePose

        estimator = MediaPipePose(video=True, min_detection=min_detection)
    try:
        return detect_frames(
            frames,
            (frames.width, frames.height),
            estimator,
            fps=frames.fps,
            follow=follow,
            progress=progress,
            total=frames.frames,
            source=str(frames.path),
        )
    finally:
        if own:
            estimator.close()
