"""The example input files in examples/: every keypoint layout reads to the same joints, the camera
reads and sees them, and the files are what examples/make_examples.py writes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from eigenmotion.io import read_camera
from eigenmotion.io.keypoints import read_keypoints
from eigenmotion.retarget import CANONICAL_JOINTS

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
LAYOUT_FILES = {
    "coco17": "keypoints_coco17.json",
    "body25": "keypoints_body25.json",
    "body25b": "keypoints_body25b.json",
    "mediapipe33": "keypoints_mediapipe33.json",
}


def _generator():
    spec = importlib.util.spec_from_file_location("make_examples", EXAMPLES / "make_examples.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_keypoints_agree_across_layouts_and_lie_in_the_camera():
    cam = read_camera(EXAMPLES / "camera.json")
    assert (cam.width, cam.height) == (640, 480)
    read = {}
    for layout, name in LAYOUT_FILES.items():
        # body25b must be named; the others are recognised from the file
        kp = read_keypoints(EXAMPLES / name, "body25b" if layout == "body25b" else None, image_size=(640, 480))
        assert kp.layout == layout and kp.points.shape[0] == 8 and kp.missing_frames == [5], name
        kp.check_image(cam.width, cam.height, name)
        read[layout] = kp
    for joint in ("head", "l_shoulder", "r_wrist", "l_hip", "r_knee", "l_ankle"):
        j = CANONICAL_JOINTS.index(joint)
        cols = {layout: list(kp.joints).index(j) for layout, kp in read.items()}
        ref = read["coco17"].points[:, cols["coco17"]]
        for layout, kp in read.items():
            np.testing.assert_allclose(kp.points[:, cols[layout]], ref, atol=0.01, err_msg=f"{layout} {joint}")
    # the camera sees a person of plausible size: head to ankle 100-400 pixels
    kp = read["coco17"]
    height = kp.points[0, list(kp.joints).index(CANONICAL_JOINTS.index("l_ankle")), 1] - kp.points[0, 0, 1]
    assert 100 < height < 400


def test_examples_are_what_the_generator_writes(tmp_path):
    _generator().main(tmp_path)
    for name in ["camera.json", *LAYOUT_FILES.values()]:
        assert (tmp_path / name).read_text() == (EXAMPLES / name).read_text(), f"examples/{name} is stale"
