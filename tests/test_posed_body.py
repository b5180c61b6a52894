"""The posed body's frame and attached-point derivatives, against central differences."""

from __future__ import annotations

import numpy as np
import pytest

import eigenmotion as em
from eigenmotion.kinematics import forward_with_frames, forward_with_jacobian, pose_body
from eigenmotion.shape import with_offsets as set_offsets
from tests.conftest import bundled

EPS = 1e-6


def _pose(trial: str):
    m = em.load_motion(bundled(trial))[40:42]
    return m.skeleton, m.pose_vectors()


def _frames(skel, x):
    return forward_with_frames(skel, x[:, :3], x[:, 3:6], x[:, 6:])[1]


@pytest.mark.parametrize("trial", ["07_01", "07_03"])  # ASF/AMC (own frames) and BVH (parent frames)
def test_rotation_jacobian_is_the_frames_angular_velocity(trial):
    skel, x = _pose(trial)
    body = pose_body(skel, x[:, :3], x[:, 3:6], x[:, 6:], with_jacobian=True)
    w = body.rotation_jacobian
    assert w.shape == (2, skel.n_joints, 3, 6 + skel.n_dofs)
    _, jac = forward_with_jacobian(skel, x[:, :3], x[:, 3:6], x[:, 6:])
    np.testing.assert_array_equal(body.jacobian, jac)
    for k in range(x.shape[1]):
        xp, xm = x.copy(), x.copy()
        xp[:, k] += EPS
        xm[:, k] -= EPS
        d_frames = (_frames(skel, xp) - _frames(skel, xm)) / (2 * EPS)  # (F, J, 3, 3)
        # dG = [w]x G  <=>  dG G^T = [w]x
        omega = d_frames @ np.swapaxes(body.frames, -1, -2)
        expected = np.stack([omega[..., 2, 1], omega[..., 0, 2], omega[..., 1, 0]], axis=-1)
        np.testing.assert_allclose(w[..., k], expected, atol=1e-7)


@pytest.mark.parametrize("trial", ["07_01", "07_03"])
def test_attached_points_follow_their_joint_frame(trial):
    skel, x = _pose(trial)
    rng = np.random.default_rng(3)
    local = rng.normal(size=(5, 3)) * 0.1
    joint = skel.index("l_knee") if "l_knee" in skel.names else 5
    with_offsets = skel.convention == "parent"
    body = pose_body(skel, x[:, :3], x[:, 3:6], x[:, 6:], with_jacobian=True, with_offsets=with_offsets)
    pts, jac = body.attached(joint, local)
    assert jac is not None and jac.shape == (2, 5, 3, body.n_parameters)
    pos = body.positions[:, joint, None] + np.einsum("fab,nb->fna", body.frames[:, joint], local)
    np.testing.assert_allclose(pts, pos, atol=1e-12)

    def points(xx):
        b = pose_body(skel, xx[:, :3], xx[:, 3:6], xx[:, 6:])
        return b.attached(joint, local)[0]

    for k in range(x.shape[1]):
        xp, xm = x.copy(), x.copy()
        xp[:, k] += EPS
        xm[:, k] -= EPS
        np.testing.assert_allclose(jac[..., k], (points(xp) - points(xm)) / (2 * EPS), atol=1e-7)
    if with_offsets:
        for c in range(0, 3 * (skel.n_joints - 1), 7):  # a spread of offset columns
            op, om = skel.offsets.copy(), skel.offsets.copy()
            op[1 + c // 3, c % 3] += EPS
            om[1 + c // 3, c % 3] -= EPS
            fd = []
            for o in (op, om):
                b = pose_body(set_offsets(skel, o), x[:, :3], x[:, 3:6], x[:, 6:])
                fd.append(b.attached(joint, local)[0])
            np.testing.assert_allclose(jac[..., body.n_pose + c], (fd[0] - fd[1]) / (2 * EPS), atol=1e-7)


def test_pose_body_checks_its_angles():
    skel, x = _pose("07_01")
    with pytest.raises(ValueError, match="expected"):
        pose_body(skel, x[:, :3], x[:, 3:6], x[:, 6:-1])
    body = pose_body(skel, x[:, :3], x[:, 3:6], x[:, 6:])
    with pytest.raises(ValueError, match="without derivatives"):
        _ = body.rotation_jacobian
