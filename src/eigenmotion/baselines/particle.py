"""Baseline (b): particle filters in the motion model's state space, with the same likelihood.

State per particle: style alpha (m), phase mu and root pose g (6), plus the last frame's
phase rate and root velocity for a constant-velocity prediction. The likelihood of a
particle is ``exp(-F_obs / (2 T))`` with F_obs the tracker's own observation energy and T a
temperature. Condensation resamples and diffuses once per frame; the annealed particle filter
(Deutscher et al.) runs several layers per frame with a growing exponent and shrinking noise.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..kinematics import forward, pose_body
from ..models import MotionModel
from ..skeleton import Skeleton
from ..tracking.window import TrackResult


@dataclass(frozen=True)
class ParticleOptions:
    """Settings of :func:`track_particles`; the diffusion sds are per frame and layer (the
    initial particles spread three times as far)."""

    particles: int = 500  # particles, the same number every frame
    layers: int = 1  # annealing layers per frame; 1: Condensation
    temperature: float = 20.0  # T of the likelihood exp(-F_obs / (2 T)), units of F_obs (px^2 for 2D joints)
    sigma_alpha: float = 0.05  # sd of the first style coefficient; of the k-th: times sqrt(lambda_k / lambda_1)
    sigma_mu: float = 0.004  # sd of the phase mu, cycles (cyclic) or fractions of the motion
    sigma_root_m: float = 0.01  # sd of each root position coordinate, metres
    sigma_root_rad: float = 0.02  # sd of each root rotation angle, radians
    anneal_shrink: float = 0.6  # factor on every diffusion sd from one annealing layer to the next


def _energy(model: MotionModel, skel: Skeleton, terms: Sequence, t: int, states: NDArray) -> NDArray:
    m = model.n_components
    alpha, mu, g = states[:, :m], states[:, m], states[:, m + 1 : m + 7]
    angles = model.pose(mu, alpha).pose
    body = pose_body(skel, g[:, :3], g[:, 3:], angles)  # one "frame" per particle, all at t
    frames = np.full(len(states), t)
    total = np.zeros(len(states))
    for term in terms:
        r, _ = term.residuals(frames, body)
        total += (r**2).sum(1)
    return total


def _resample(rng: np.random.Generator, weights: NDArray) -> NDArray:
    """Systematic resampling."""
    n = len(weights)
    c = np.cumsum(weights)
    c[-1] = 1.0
    return np.searchsorted(c, (rng.random() + np.arange(n)) / n)


def track_particles(
    model: MotionModel,
    skel: Skeleton,
    terms: Sequence,
    n_frames: int,
    fps: float,
    mu0: float,
    g0: NDArray,
    rate: float,
    rng: np.random.Generator,
    options: ParticleOptions = ParticleOptions(),
) -> TrackResult:
    """Track with Condensation (``layers=1``) or the annealed particle filter (``layers>1``).

    The estimate of each frame is the weighted mean particle of the last layer.
    """
    o = options
    m = model.n_components
    n_state = m + 7
    sd = np.concatenate(
        [
            o.sigma_alpha * np.sqrt(model.pca.eigenvalues_[:m]) / np.sqrt(model.pca.eigenvalues_[0]),
            [o.sigma_mu],
            [o.sigma_root_m] * 3,
            [o.sigma_root_rad] * 3,
        ]
    )
    p = np.zeros((o.particles, n_state))
    p[:, m] = mu0
    p[:, m + 1 :] = g0
    p += rng.normal(size=p.shape) * sd * 3
    vel = np.zeros((o.particles, 7))
    vel[:, 0] = rate
    est = np.zeros((n_frames, n_state))
    cost = np.zeros(n_frames)
    for t in range(n_frames):
        prev = p[:, m:].copy()
        p[:, m:] += vel  # constant-velocity prediction of phase and root
        scale = 1.0
        for layer in range(o.layers):
            p = p + rng.normal(size=p.shape) * sd * scale
            e = _energy(model, skel, terms, t, p)
            beta = (layer + 1) / o.layers
            logw = -0.5 * beta * (e - e.min()) / o.temperature
            w = np.exp(logw)
            w /= w.sum()
            if layer == o.layers - 1:
                est[t] = w @ p
                cost[t] = float(w @ e)
            idx = _resample(rng, w)
            p, prev = p[idx], prev[idx]
            scale *= o.anneal_shrink
        vel = p[:, m:] - prev
    alpha, mu, g = est[:, :m], est[:, m], est[:, m + 1 :]
    angles = model.pose(mu, alpha).pose
    joints = forward(skel, g[:, :3], g[:, 3:], angles)
    return TrackResult(alpha, mu, g, angles, joints, cost, np.full(n_frames, o.layers), skel, fps)
