"""Write the example input files of this folder (keypoints in every supported layout, a camera).

    python examples/make_examples.py [OUT_DIR]     # default: this folder

Eight frames (30 fps) of the bundled CMU walk 07_01, its canonical joints projected through the
evaluation protocol's virtual 640 x 480 side camera (``camera.json``). Frame 5 has no detection
in every file, to show how each format says so. Track them with, for example:

    eigenmotion learn --activity walk -o walk.npz
    eigenmotion track walk.npz --keypoints examples/keypoints_coco17.json --camera examples/camera.json -o out/ex
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from eigenmotion import data
from eigenmotion.evaluation.protocol import synthetic_sequence
from eigenmotion.io.keypoints import LAYOUTS, SIZES
from eigenmotion.retarget import CANONICAL_JOINTS

FRAMES, MISSING, CONFIDENCE = 8, 5, 0.9


def _pose(layout: str, uv_t: np.ndarray) -> np.ndarray:
    """(n, 3) x, y, confidence of a detector layout from canonical joint pixels; joints the
    layout has but the canonical model does not (eyes, ears, heels, ...) are 0, 0, 0."""
    out = np.zeros((SIZES[layout], 3))
    for i, name in LAYOUTS[layout].items():
        out[i] = [*uv_t[CANONICAL_JOINTS.index(name)], CONFIDENCE]
    return out


def _round(v):
    return [_round(x) for x in v] if isinstance(v, list) else round(v, 9) if isinstance(v, float) else v


def _flat(a: np.ndarray) -> list[float]:
    return [round(float(v), 2) for v in a.reshape(-1)]


def main(out: Path) -> list[Path]:
    seq = synthetic_sequence(data.trial("07_01").path, every=4)
    cam = seq.camera
    uv = cam.project(seq.truth[:FRAMES])  # (T, 19, 2) pixels
    out.mkdir(parents=True, exist_ok=True)
    d = cam.to_dict() | {"name": "side", "dist": [0.0, 0.0, 0.0, 0.0, 0.0]}
    camera = "{\n" + ",\n".join(f"  {json.dumps(k)}: {json.dumps(_round(v))}" for k, v in d.items()) + "\n}\n"
    (out / "camera.json").write_text(camera)
    written = [out / "camera.json"]

    coco = [
        {"image_id": t, "category_id": 1, "keypoints": _flat(_pose("coco17", uv[t])), "score": CONFIDENCE}
        for t in range(FRAMES)
        if t != MISSING
    ]
    files: dict[str, object] = {"keypoints_coco17.json": coco}
    for layout in ("body25", "body25b"):
        files[f"keypoints_{layout}.json"] = [
            {
                "version": 1.3,
                "people": []
                if t == MISSING
                else [{"person_id": [-1], "pose_keypoints_2d": _flat(_pose(layout, uv[t]))}],
            }
            for t in range(FRAMES)
        ]
    mp = []
    for t in range(FRAMES):
        lms = []
        if t != MISSING:
            for x, y, c in _pose("mediapipe33", uv[t]):
                lms.append({"x": round(x / cam.width, 5), "y": round(y / cam.height, 5), "z": 0.0, "visibility": c})
        mp.append({"frame": t, "image_size": [cam.width, cam.height], "landmarks": lms})
    files["keypoints_mediapipe33.json"] = mp
    for name, content in files.items():
        path = out / name
        if isinstance(content, list) and name != "keypoints_mediapipe33.json":
            text = "[\n" + ",\n".join(json.dumps(item) for item in content) + "\n]\n"
        else:
            text = "[\n" + ",\n".join(json.dumps(item, separators=(",", ":")) for item in content) + "\n]\n"  # type: ignore[union-attr]
        path.write_text(text)
        written.append(path)
    return written


if __name__ == "__main__":
    for p in main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parent):
        print(f"wrote {p}")
