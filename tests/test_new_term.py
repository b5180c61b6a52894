"""A cue defined here, outside the package, tracks through the window and the refinement.

The term observes skin markers: points fixed in a joint's frame away from the joint (what an
optical motion-capture system sees). It needs the posed body's joint frames and their
derivatives, which no joint-position term uses, and it offers none of the optional
capabilities (no cameras, no joint tracks, no compiled kernel).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from eigenmotion.kinematics import PosedBody, pose_body
from eigenmotion.tracking import (
    BodyFit,
    JointObservations,
    ObservationTerm,
    RefineOptions,
    SeenByCameras,
    Tracker,
    TrackerOptions,
    refine,
)
from eigenmotion.tracking.refine import sequence_energy
from tests.conftest import residual_jacobian_fd
from tests.test_refine import assert_energy_jacobian
from tests.test_shape import _prior
from tests.test_tracking import toy_model

ALPHA = np.array([0.4, -0.2, 0.1])


@dataclass(frozen=True, eq=False)
class MarkerTerm:
    """Markers at ``local`` (K, 3) in the frames of ``joints`` (K,), observed at ``points``
    (T, K, 3) metres; residual = model marker - observed marker."""

    points: NDArray
    joints: tuple[int, ...]
    local: NDArray
    weight: float = 1e4

    @property
    def n_frames(self) -> int:
        return len(self.points)

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        xs, jacs = [], []
        for joint, local in zip(self.joints, self.local, strict=True):
            x, jx = body.attached(joint, local[None])
            xs.append(x[:, 0])
            jacs.append(None if jx is None else jx[:, 0])
        sw = np.sqrt(self.weight)
        r = (np.stack(xs, axis=1) - self.points[frames]).reshape(len(frames), -1) * sw
        if body.jacobian is None:
            return r, None
        return r, np.stack(jacs, axis=1).reshape(len(frames), -1, body.n_parameters) * sw  # type: ignore[arg-type]

    def observed(self, frames: NDArray) -> NDArray:
        return np.ones((len(frames), 3 * len(self.joints)), bool)

    def subset(self, frames: NDArray) -> MarkerTerm:
        return replace(self, points=self.points[frames])


def _markers(model, skel=None, n=45, fps=30.0):
    """A model motion walking along z, seen through eight skin markers; the truth's joints."""
    skel = skel or model.skeleton
    mu = 0.15 + np.arange(n) / fps
    g = np.zeros((n, 6))
    g[:, 1] = 1.0
    g[:, 2] = 1.1 * np.arange(n) / fps
    body = pose_body(skel, g[:, :3], g[:, 3:], model.pose(mu, ALPHA).pose)
    names = ["pelvis", "chest", "head", "l_knee", "r_knee", "l_elbow", "r_elbow", "l_ankle"]
    joints = tuple(skel.index(nm) for nm in names)
    local = np.random.default_rng(5).normal(size=(len(joints), 3)) * 0.08
    points = np.stack([body.attached(j, loc[None])[0][:, 0] for j, loc in zip(joints, local, strict=True)], axis=1)
    return MarkerTerm(points, joints, local), body.positions, mu, g


def test_the_marker_term_speaks_the_protocol_and_nothing_more():
    term, *_ = _markers(toy_model())
    assert isinstance(term, ObservationTerm)
    assert not isinstance(term, (JointObservations, SeenByCameras))


def test_window_energy_with_the_new_term_matches_finite_differences():
    model = toy_model()
    term, _, mu, g = _markers(model)
    tracker = Tracker(model, options=TrackerOptions(components=None))
    frames = np.arange(10, 13)
    energy = tracker.window_energy([term], frames, 30.0, mu[8:10], g[8:10], ALPHA)
    assert not energy.compiled
    s = energy.layout.pack(ALPHA + 0.05, mu[frames] + 0.01, g[frames] + 0.02)
    _, jac = energy(s, True)
    assert jac is not None
    num = residual_jacobian_fd(energy, s)
    np.testing.assert_allclose(jac, num, atol=1e-5 * np.abs(jac).max())


def test_the_new_term_tracks_a_model_motion_through_window_and_refinement():
    model = toy_model()
    term, truth, mu, g = _markers(model)
    tracker = Tracker(model, options=TrackerOptions(components=None))
    # the markers carry no joint tracks: the start search begins at the origin, 1 m from the body
    tracked = tracker.track([term], term.n_frames, 30.0)
    err_window = np.linalg.norm(tracked.joints3d - truth, axis=-1).mean()
    refined = refine(tracker, [term], tracked)
    err_refined = np.linalg.norm(refined.joints3d - truth, axis=-1).mean()
    # measured: window 0.48 mm, refined 0.22 mm; at the true root and phase, the mean style is
    # 9.3 mm off, and the true style a quarter cycle late 101 mm
    mean_pose = pose_body(model.skeleton, g[:, :3], g[:, 3:], model.pose(mu, np.zeros(3)).pose).positions
    assert np.linalg.norm(mean_pose - truth, axis=-1).mean() > 0.008
    assert err_window < 0.002
    assert err_refined < 0.002
    assert not tracked.reinitialised


def test_sequence_energy_with_the_new_term_and_the_body_matches_finite_differences():
    model = toy_model()
    prior = _prior()
    skel = prior.skeleton(1.7)
    term, _, mu, g = _markers(model, skel, n=8)
    tracker = Tracker(model, skel, options=TrackerOptions(components=None))
    start = tracker.track([term], 8, 30.0, mu0=mu, g0=g)
    energy = sequence_energy(tracker, [term], start, RefineOptions(), body=BodyFit(prior, 1.75))
    num = assert_energy_jacobian(energy)
    assert np.abs(num[:, -3 * 18 :]).max() > 0  # the offsets move the markers
