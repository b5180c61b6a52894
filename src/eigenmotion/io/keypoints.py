"""2D keypoint files of common detectors, mapped onto the canonical joints.

Layouts: COCO-17 (a COCO results / annotations JSON), OpenPose BODY_25 and BODY_25B (one JSON
per frame in a folder, or a list of such frames in one file; BODY_25B is COCO-17's order followed
by neck, head top and the feet, and has to be named: it has BODY_25's size), MediaPipe Pose 33
(JSON: a list of frames, each a list of landmarks with normalised x, y and a visibility, or a
dict with such a list under ``landmarks``; empty or null for a frame without a detection).
Missing detections are NaN.
Detector joints are not mocap joint centres (a detector's hip sits higher and wider than the
mocap hip centre, its "nose" stands in for the head point): expect a few centimetres of
systematic offset, which the per-joint confidences and a robust loss can absorb.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError
from ..retarget.canonical import CANONICAL_JOINTS

# detector joint index -> canonical joint
LAYOUTS: dict[str, dict[int, str]] = {
    "coco17": {
        0: "head",
        5: "l_shoulder",
        6: "r_shoulder",
        7: "l_elbow",
        8: "r_elbow",
        9: "l_wrist",
        10: "r_wrist",
        11: "l_hip",
        12: "r_hip",
        13: "l_knee",
        14: "r_knee",
        15: "l_ankle",
        16: "r_ankle",
    },
    "body25": {
        0: "head",
        1: "chest",
        2: "r_shoulder",
        3: "r_elbow",
        4: "r_wrist",
        5: "l_shoulder",
        6: "l_elbow",
        7: "l_wrist",
        8: "pelvis",
        9: "r_hip",
        10: "r_knee",
        11: "r_ankle",
        12: "l_hip",
        13: "l_knee",
        14: "l_ankle",
        19: "l_toe",
        22: "r_toe",
    },
    # OpenPose BODY_25B: COCO-17, then 17 neck, 18 head top, 19-21 left big toe / small toe / heel, 22-24 right
    "body25b": {
        0: "head",
        5: "l_shoulder",
        6: "r_shoulder",
        7: "l_elbow",
        8: "r_elbow",
        9: "l_wrist",
        10: "r_wrist",
        11: "l_hip",
        12: "r_hip",
        13: "l_knee",
        14: "r_knee",
        15: "l_ankle",
        16: "r_ankle",
        17: "chest",
        19: "l_toe",
        22: "r_toe",
    },
    "mediapipe33": {
        0: "head",
        11: "l_shoulder",
        12: "r_shoulder",
        13: "l_elbow",
        14: "r_elbow",
        15: "l_wrist",
        16: "r_wrist",
        23: "l_hip",
        24: "r_hip",
        25: "l_knee",
        26: "r_knee",
        27: "l_ankle",
        28: "r_ankle",
        31: "l_toe",
        32: "r_toe",
    },
}
SIZES = {"coco17": 17, "body25": 25, "body25b": 25, "mediapipe33": 33}
OPENPOSE_LAYOUTS = ("body25", "body25b")


@dataclass(frozen=True)
class Keypoints2D:
    """Detections mapped onto canonical joints.

    Attributes
    ----------
    points : (T, K, 2) pixels, NaN where missing
    confidence : (T, K) in [0, 1]
    joints : (K,) canonical joint index of each column
    layout : str
    missing_frames : list of int, frames with no detection at all
    """

    points: NDArray
    confidence: NDArray
    joints: NDArray
    layout: str
    missing_frames: list[int]

    def check_image(self, width: int, height: int, path: str | Path | None = None, margin: float = 0.5) -> None:
        """Clear error when detections fall far outside the camera's image (wrong image size)."""
        p = self.points[np.isfinite(self.points).all(-1)]
        if len(p) == 0:
            raise MotionFileError("no keypoint is detected in any frame", path)
        lo = -margin * np.array([width, height])
        hi = (1 + margin) * np.array([width, height])
        if np.any(p < lo) or np.any(p > hi):
            raise MotionFileError(
                f"keypoints span x {p[:, 0].min():.0f}..{p[:, 0].max():.0f}, y {p[:, 1].min():.0f}..{p[:, 1].max():.0f}: "
                f"outside the camera's {width} x {height} image; wrong image size or camera?",
                path,
            )


def _rows(layout: str, triples: list, path, where: str) -> tuple[NDArray, NDArray]:
    """(x, y) and confidence of one pose; a joint with a non-finite number (NaN, inf, null) is
    a missing detection (confidence 0), as detectors write them."""
    n = SIZES[layout]
    try:
        a = np.asarray([np.nan if v is None else v for v in triples], dtype=float)
    except (TypeError, ValueError):
        raise MotionFileError(
            f"{where}: keypoints must be a flat list of numbers (x, y, confidence, ...)", path
        ) from None
    if a.ndim != 1 or a.size != 3 * n:
        raise MotionFileError(f"{where}: {a.size} numbers, a {layout} pose needs {3 * n} (x, y, confidence)", path)
    a = a.reshape(n, 3)
    bad = ~np.isfinite(a).all(axis=1)
    xy, conf = a[:, :2].copy(), a[:, 2].copy()
    xy[bad] = np.nan
    conf[bad] = 0.0
    return xy, conf


def _assemble(layout: str, frames: list[tuple[NDArray, NDArray] | None], path) -> Keypoints2D:
    mapping = LAYOUTS[layout]
    cols = sorted(mapping)
    t = len(frames)
    pts = np.full((t, len(cols), 2), np.nan)
    conf = np.zeros((t, len(cols)))
    missing = []
    for i, fr in enumerate(frames):
        if fr is None:
            missing.append(i)
            continue
        xy, c = fr
        pts[i] = xy[cols]
        conf[i] = np.clip(c[cols], 0, 1)
    pts[conf <= 0] = np.nan  # confidence 0 means "not detected"
    # a frame whose every joint is missing (confidence 0, NaN) has no detection either
    no_detection = ~np.isfinite(pts).all(-1).any(-1)
    missing = sorted(set(missing) | set(np.flatnonzero(no_detection).tolist()))
    joints = np.array([CANONICAL_JOINTS.index(mapping[c]) for c in cols])
    return Keypoints2D(pts, conf, joints, layout, missing)


def _best_person(people: list, key: str, layout: str, path, where: str):
    """The pose of the most confident person (the sum of its joints' finite confidences)."""
    if not people:
        return None
    if not isinstance(people, list) or not all(isinstance(p, dict) for p in people):
        raise MotionFileError(f"{where}: expected a list of people, each with {key!r}", path)
    poses = [_rows(layout, p.get(key, []), path, where) for p in people]
    return max(poses, key=lambda pose: float(np.sum(pose[1])))


def read_keypoints(
    path: str | Path, layout: str | None = None, image_size: tuple[int, int] | None = None
) -> Keypoints2D:
    """Read a detector's 2D keypoints (``layout`` coco17 / body25 / body25b / mediapipe33, guessed
    when omitted; OpenPose files are taken as BODY_25 unless ``layout="body25b"``).

    ``image_size`` (width, height) is needed for MediaPipe's normalised coordinates.
    """
    p = Path(path)
    if layout is not None and layout not in LAYOUTS:
        raise MotionFileError(f"unknown keypoint layout {layout!r}; known: {', '.join(LAYOUTS)}", p)
    if p.is_dir():
        op = layout or "body25"
        if op not in OPENPOSE_LAYOUTS:
            raise MotionFileError(f"a folder holds OpenPose frames (body25 or body25b), not {op}", p)
        files = sorted(p.glob("*.json"))
        if not files:
            raise MotionFileError("folder holds no OpenPose .json files", p)
        frames = []
        for f in files:
            try:
                d = json.loads(f.read_text())
            except json.JSONDecodeError as exc:
                raise MotionFileError(f"not JSON: {exc.msg}", f, exc.lineno) from exc
            frames.append(_best_person(d.get("people", []), "pose_keypoints_2d", op, f, "people"))
        return _assemble(op, frames, p)
    if not p.is_file():
        raise MotionFileError("keypoint file not found", p)
    try:
        d = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise MotionFileError(f"not JSON: {exc.msg}", p, exc.lineno) from exc
    except UnicodeDecodeError:
        raise MotionFileError("not a JSON text file", p) from None
    if d in ([], {}) or (isinstance(d, dict) and d.get("annotations") == []):
        raise MotionFileError("holds no keypoints (an empty list)", p)
    if layout is not None and layout not in LAYOUTS:
        raise MotionFileError(f"unknown keypoint layout {layout!r}; known: {', '.join(LAYOUTS)}", p)
    try:
        guessed: str | None = _guess(d, p)
    except MotionFileError:
        if layout is None:
            raise
        guessed = None
    same_family = {guessed, layout} <= set(OPENPOSE_LAYOUTS)  # BODY_25 and BODY_25B files look alike
    if layout is not None and guessed is not None and guessed != layout and not same_family:
        raise MotionFileError(
            f"these are {guessed} keypoints, not {layout}: give --layout {guessed} "
            "(or leave --layout out to detect it)",
            p,
        )
    layout = layout or guessed
    if layout == "coco17":
        anns = d["annotations"] if isinstance(d, dict) and "annotations" in d else d
        if not isinstance(anns, list):
            raise MotionFileError("COCO keypoints must be a list of annotations with image_id and keypoints", p)
        by_frame: dict[int, list] = {}
        for k, a in enumerate(anns):
            if not isinstance(a, dict) or "image_id" not in a or "keypoints" not in a:
                raise MotionFileError(f"annotation {k} lacks image_id or keypoints", p)
            try:
                image_id = int(a["image_id"])
            except (TypeError, ValueError):
                raise MotionFileError(f"annotation {k}: image_id {a['image_id']!r} is not a frame number", p) from None
            by_frame.setdefault(image_id, []).append(a)
        first, last = min(by_frame), max(by_frame)
        frames = [
            _best_person(by_frame.get(i, []), "keypoints", "coco17", p, f"image_id {i}") for i in range(first, last + 1)
        ]
        return _assemble("coco17", frames, p)
    if layout in OPENPOSE_LAYOUTS:
        items = d if isinstance(d, list) else [d]
        if not all(isinstance(f, dict) for f in items):
            raise MotionFileError('OpenPose keypoints must be frames, each {"people": [...]}', p)
        frames = [
            _best_person(f.get("people", []), "pose_keypoints_2d", layout, p, f"frame {i}") for i, f in enumerate(items)
        ]
        return _assemble(layout, frames, p)
    # mediapipe33
    if image_size is None:
        raise MotionFileError("MediaPipe landmarks are normalised: give the image size (width, height)", p)
    w, h = image_size
    frames_mp: list[tuple[NDArray, NDArray] | None] = []
    if not isinstance(d, list):
        raise MotionFileError("MediaPipe landmarks must be a list of frames", p)
    for i, fr in enumerate(d):
        lms = fr.get("landmarks") if isinstance(fr, dict) else fr
        if not lms:
            frames_mp.append(None)
            continue
        if not isinstance(lms, list) or len(lms) != 33:
            raise MotionFileError(f"frame {i}: {len(lms)} landmarks, MediaPipe Pose has 33", p)
        try:
            triples = [v for lm in lms for v in (lm["x"] * w, lm["y"] * h, lm.get("visibility", 1.0))]
        except (KeyError, TypeError, AttributeError):
            raise MotionFileError(f"frame {i}: each landmark needs numbers x, y (and visibility)", p) from None
        frames_mp.append(_rows("mediapipe33", triples, p, f"frame {i}"))
    return _assemble("mediapipe33", frames_mp, p)


def _guess(d, path) -> str:
    if isinstance(d, dict) and "annotations" in d:
        return "coco17"
    if isinstance(d, dict) and "people" in d:
        return "body25"
    if isinstance(d, list) and any(f is not None for f in d):
        first = next(f for f in d if f is not None)  # frames without a detection may be null
        if isinstance(first, dict) and "keypoints" in first:
            return "coco17"
        if isinstance(first, dict) and "people" in first:
            return "body25"
        if (isinstance(first, dict) and "landmarks" in first) or isinstance(first, list):
            return "mediapipe33"
    raise MotionFileError("unknown keypoint layout; pass layout= (coco17, body25, body25b, mediapipe33)", path)
