"""Background subtraction on a textured background with sensor noise."""

from __future__ import annotations

import numpy as np
import pytest

from eigenmotion.images import masks_from_background


def _scene(seed=0, n=3, h=90, w=120):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w]
    bg = np.stack([128 + 60 * np.sin(xx / 7.0 + c) * np.cos(yy / 11.0) for c in range(3)], -1)
    bg += rng.normal(size=bg.shape) * 10  # clutter, fixed
    frames, truth = [], []
    for t in range(n):
        person = ((xx - 40 - 10 * t) / 12.0) ** 2 + ((yy - 45) / 30.0) ** 2 <= 1.0
        img = bg.copy()
        img[person] = [200, 60, 40]
        img += rng.normal(size=img.shape) * 3  # sensor noise
        frames.append(np.clip(img, 0, 255).astype(np.uint8))
        truth.append(person)
    return np.array(frames), np.clip(bg, 0, 255).astype(np.uint8), np.array(truth)


def test_the_person_is_found_on_a_cluttered_background():
    frames, bg, truth = _scene()
    masks = masks_from_background(frames, bg)
    for m, t in zip(masks, truth, strict=True):
        iou = (m & t).sum() / (m | t).sum()
        assert iou > 0.9, iou


def test_a_background_that_does_not_match_is_a_clear_error():
    frames, bg, _ = _scene()
    with pytest.raises(ValueError, match="does not match"):
        masks_from_background(frames, bg[:-1])


def test_an_empty_scene_gives_an_empty_mask():
    _, bg, _ = _scene()
    still = np.clip(bg.astype(float) + np.random.default_rng(1).normal(size=bg.shape) * 3, 0, 255).astype(np.uint8)
    assert not masks_from_background(still[None], bg).any()
