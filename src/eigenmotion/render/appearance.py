"""What the rendered body and its surroundings look like: procedural textures, shading, a
cluttered background.

The body's texture is a function of the part and of the hit point in the part's own frame
(:attr:`eigenmotion.render.RayCast.local`), so it moves with the body: a patch of the thigh
keeps its pattern from frame to frame, which is what optical flow and correlation matching
need. It blends value noise at three scales (9, 3.5 and 1.5 cm) with a 7 cm checker, between a
dark and a light shade of a colour of its own per part. The background is one image per
sequence (built from the seed alone), so that background subtraction has a clean plate.
Everything is deterministic given the seed.
"""

from __future__ import annotations

import colorsys

import numpy as np
from numpy.typing import NDArray

NOISE_PERIODS_M = (0.09, 0.035, 0.015)  # value-noise lattice spacings on the body
NOISE_WEIGHTS = (0.5, 0.3, 0.2)
CHECKER_M = 0.07
CHECKER_WEIGHT = 0.4
GOLDEN = 0.6180339887498949

_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_PRIMES = (np.uint64(0x9E3779B97F4A7C15), np.uint64(0xC2B2AE3D27D4EB4F), np.uint64(0x165667B19E3779F9))


def _mix(h: NDArray) -> NDArray:
    """A 64-bit integer finaliser (splitmix64's): every input bit reaches every output bit."""
    h = h ^ (h >> np.uint64(30))
    h = h * _M1
    h = h ^ (h >> np.uint64(27))
    h = h * _M2
    return h ^ (h >> np.uint64(31))


def key_of(*values: int) -> np.uint64:
    """One 64-bit hash key of a few integers (a seed, a part, a layer)."""
    h = np.zeros(1, np.uint64)
    for v in values:
        h = _mix(h ^ np.array([v], np.int64).view(np.uint64))
    return h[0]


def _lattice(cells: NDArray, key: NDArray | np.uint64) -> NDArray:
    """A value in [0, 1) per integer lattice point (..., d) int64 (d <= 3) and key."""
    u = cells.view(np.uint64)
    h = np.asarray(key, np.uint64)
    for axis in range(cells.shape[-1]):
        h = h ^ (u[..., axis] * _PRIMES[axis])
    return (_mix(h) >> np.uint64(11)).astype(np.float64) * 2.0**-53


def value_noise(points: NDArray, key: NDArray | np.uint64) -> NDArray:
    """Smooth value noise in [0, 1] at ``points`` (..., d), d = 2 or 3 (lattice spacing 1): the
    lattice's values blended with smoothstep weights; ``key`` (broadcast against
    ``points[..., 0]``) chooses the lattice."""
    base = np.floor(points)
    frac = points - base
    w = frac * frac * (3.0 - 2.0 * frac)
    cells = base.astype(np.int64)
    d = points.shape[-1]
    out = np.zeros(points.shape[:-1])
    for corner in range(2**d):
        offset = np.array([(corner >> a) & 1 for a in range(d)])
        weight = np.prod(np.where(offset, w, 1.0 - w), axis=-1)
        out += weight * _lattice(cells + offset, key)
    return out


def part_colours(n_parts: int, seed: int) -> tuple[NDArray, NDArray]:
    """A dark and a light RGB shade (each (K, 3) in [0, 1]) per part: hues a golden-ratio step
    apart, from a seeded start."""
    start = np.random.default_rng([seed, 2]).random()
    dark, light = [], []
    for k in range(n_parts):
        hue = (start + k * GOLDEN) % 1.0
        dark.append(colorsys.hsv_to_rgb(hue, 0.75, 0.3))
        light.append(colorsys.hsv_to_rgb((hue + 0.06) % 1.0, 0.45, 0.95))
    return np.array(dark), np.array(light)


def body_pattern(parts: NDArray, local: NDArray, seed: int) -> NDArray:
    """The texture's blend in [0, 1] at hit points ``local`` (n, 3) (metres, the part's own
    frame) of ``parts`` (n,)."""
    parts = np.asarray(parts, np.int64)
    local = np.asarray(local, np.float64)
    noise = np.zeros(len(parts))
    for layer, (period, weight) in enumerate(zip(NOISE_PERIODS_M, NOISE_WEIGHTS, strict=True)):
        keys = np.array([key_of(seed, 1, layer, int(k)) for k in range(int(parts.max(initial=-1)) + 1)], np.uint64)
        noise += weight * value_noise(local / period, keys[parts] if len(parts) else np.uint64(0))
    noise = np.clip(0.5 + 1.6 * (noise - 0.5), 0.0, 1.0)  # the sum of layers is narrower than one: stretch it
    checker = np.floor(local / CHECKER_M).astype(np.int64).sum(axis=-1) % 2
    return (1.0 - CHECKER_WEIGHT) * noise + CHECKER_WEIGHT * checker


def body_albedo(parts: NDArray, local: NDArray, seed: int, n_parts: int) -> NDArray:
    """RGB reflectance (n, 3) in [0, 1] of hit points ``local`` (n, 3) on ``parts`` (n,)."""
    dark, light = part_colours(n_parts, seed)
    t = body_pattern(parts, local, seed)[:, None]
    return dark[parts] + t * (light[parts] - dark[parts])


def lambert(normals: NDArray, light: NDArray, ambient: float) -> NDArray:
    """Diffuse shading (n,) of unit ``normals`` (n, 3) under a light from unit direction
    ``light`` (3,) (towards the light), with an ``ambient`` floor in [0, 1]."""
    return ambient + (1.0 - ambient) * np.maximum(normals @ light, 0.0)


def background(width: int, height: int, seed: int, shapes: int = 40) -> NDArray:
    """A cluttered, textured scene behind the body (H, W, 3) float in [0, 1], from ``seed``
    alone: a wall and a floor with gradients, ``shapes`` rectangles, discs and bars of their
    own colours and textures, and value noise over it all at a few scales."""
    rng = np.random.default_rng([seed, 0])
    jj, ii = np.mgrid[0:height, 0:width].astype(np.float64)
    plane = np.stack([ii, jj], -1)
    horizon = rng.uniform(0.45, 0.7) * height
    wall_top, wall_bottom, floor_near = rng.uniform(0.15, 0.85, (3, 3))
    t = np.clip(jj / max(horizon, 1.0), 0, 1)[..., None]
    wall = wall_top + t * (wall_bottom - wall_top)
    f = np.clip((jj - horizon) / max(height - horizon, 1.0), 0, 1)[..., None]
    floor = wall_bottom * 0.7 + f * (floor_near - wall_bottom * 0.7)
    image = np.where((jj >= horizon)[..., None], floor, wall)
    grains = [value_noise(plane / period, key_of(seed, 3, g)) for g, period in enumerate((3.0, 8.0, 20.0))]
    for _ in range(shapes):
        colour = rng.uniform(0.05, 0.95, 3)
        kind = rng.integers(3)
        cx, cy = rng.uniform(0, width), rng.uniform(0, height)
        size = rng.uniform(0.03, 0.25) * max(width, height)
        reach = 1.5 * size * 3.0  # beyond every shape's extent (aspects up to 3)
        rows = slice(max(0, int(cy - reach)), min(height, int(cy + reach) + 1))
        cols = slice(max(0, int(cx - reach)), min(width, int(cx + reach) + 1))
        x, y = ii[rows, cols] - cx, jj[rows, cols] - cy
        if kind == 0:  # a rectangle
            aspect = rng.uniform(0.3, 3.0)
            inside = (np.abs(x) < size * aspect / 2) & (np.abs(y) < size / aspect / 2)
        elif kind == 1:  # a disc or an ellipse
            aspect = rng.uniform(0.5, 2.0)
            inside = (x / (size / 2 * aspect)) ** 2 + (y / (size / 2 / aspect)) ** 2 < 1.0
        else:  # a bar at an angle
            angle = rng.uniform(0, np.pi)
            across = -x * np.sin(angle) + y * np.cos(angle)
            along = x * np.cos(angle) + y * np.sin(angle)
            inside = (np.abs(across) < rng.uniform(2, 12)) & (np.abs(along) < size)
        grain = grains[rng.integers(len(grains))][rows, cols][inside]
        image[rows, cols][inside] = colour * (0.75 + 0.5 * grain[:, None])
    for layer, period in enumerate((60.0, 15.0, 4.0)):
        image = image * (0.88 + 0.24 * value_noise(plane / period, key_of(seed, 4, layer))[..., None])
    return np.clip(image, 0.0, 1.0)
