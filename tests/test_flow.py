"""Patch matching between frames by normalised cross-correlation."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter, shift

from eigenmotion.images.flow import MatchOptions, match_patches


def _texture(h=120, w=160, seed=0):
    rng = np.random.default_rng(seed)
    return gaussian_filter(rng.normal(size=(h, w)), 1.5) * 60 + 128


@pytest.mark.parametrize("dx, dy", [(3.0, -2.0), (4.4, 1.7), (-7.25, 5.5)])
def test_a_shifted_texture_is_found_to_a_tenth_of_a_pixel(dx, dy):
    a = _texture()
    b = shift(a, (dy, dx), order=3, mode="nearest")
    pts = np.random.default_rng(1).uniform([30, 30], [130, 90], size=(40, 2))
    found, score = match_patches(a, b, pts)
    ok = np.isfinite(found[:, 0])
    assert ok.mean() > 0.9 and np.all(score[ok] > 0.8)
    err = found[ok] - (np.floor(pts[ok]) + [dx, dy])
    assert np.median(np.abs(err)) < 0.1 and np.abs(err).max() < 0.5


def test_flat_patches_and_patches_at_the_border_give_no_match():
    a = _texture()
    a[:, :60] = 100.0  # a flat region
    found, _ = match_patches(a, a, np.array([[30.0, 60.0], [2.0, 60.0], [100.0, 60.0]]))
    assert np.isnan(found[0]).all() and np.isnan(found[1]).all() and np.isfinite(found[2]).all()


def test_a_repetitive_pattern_is_ambiguous():
    x = np.arange(160)
    stripes = np.tile(128 + 60 * np.sin(2 * np.pi * x / 6.0), (120, 1))  # period 6 px, within the search
    found, _ = match_patches(stripes, stripes, np.array([[80.0, 60.0]]), MatchOptions(search=12))
    assert np.isnan(found).all()
