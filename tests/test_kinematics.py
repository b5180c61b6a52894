"""Forward kinematics and analytic Jacobians: real skeletons and random joint trees."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import eigenmotion as em
from eigenmotion.kinematics import forward, forward_reference, forward_with_jacobian, jacobian_reference
from tests.conftest import bundled


def numeric_jacobian(skel, x, eps=1e-6):
    """Central differences of forward() w.r.t. the pose vector x = [t, r, angles] (T, 6 + D)."""
    cols = []
    for k in range(x.shape[1]):
        xp, xm = x.copy(), x.copy()
        xp[:, k] += eps
        xm[:, k] -= eps
        fp = forward(skel, xp[:, :3], xp[:, 3:6], xp[:, 6:])
        fm = forward(skel, xm[:, :3], xm[:, 3:6], xm[:, 6:])
        cols.append((fp - fm) / (2 * eps))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("trial", ["07_01", "07_03", "64_02", "64_08"])
def test_jacobian_matches_central_differences_on_real_files(trial):
    m = em.load_motion(bundled(trial))[50:53]
    x = m.pose_vectors()
    _, jac = forward_with_jacobian(m.skeleton, m.root_position, m.root_rotation, m.angles)
    np.testing.assert_allclose(jac, numeric_jacobian(m.skeleton, x), atol=1e-7)


@pytest.mark.parametrize("trial", ["07_01", "07_03"])
def test_fast_kernels_equal_reference(trial):
    m = em.load_motion(bundled(trial))[:5]
    args = (m.skeleton, m.root_position, m.root_rotation, m.angles)
    pos, jac = forward_with_jacobian(*args)
    np.testing.assert_allclose(pos, forward_reference(*args), atol=1e-12)
    np.testing.assert_allclose(jac, jacobian_reference(*args), atol=1e-12)


@st.composite
def random_tree(draw):
    n = draw(st.integers(1, 9))
    parents = [-1] + [draw(st.integers(0, j - 1)) for j in range(1, n)]
    axes_pool = ["", "x", "y", "z", "xz", "zx", "yx", "xyz", "zyx", "zxy", "yzx", "v", "v"]
    joint_axes = [draw(st.sampled_from(["xyz", "zyx", "zxy", "yxz"]))] + [
        draw(st.sampled_from(axes_pool)) for _ in range(1, n)
    ]
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    offsets = rng.normal(size=(n, 3)) * 0.3
    pre = Rotation.random(n, random_state=seed).as_matrix() if draw(st.booleans()) else None
    conv = draw(st.sampled_from(["parent", "own"]))
    skel = em.Skeleton(
        tuple(f"j{i}" for i in range(n)), np.array(parents), offsets, tuple(joint_axes), pre, convention=conv
    )
    frames = draw(st.integers(1, 3))
    x = np.concatenate([rng.normal(size=(frames, 3)), rng.uniform(-np.pi, np.pi, (frames, 3 + skel.n_dofs))], axis=1)
    return skel, x


@settings(max_examples=60, deadline=None)
@given(random_tree())
def test_jacobian_on_random_trees(case):
    skel, x = case
    pos, jac = forward_with_jacobian(skel, x[:, :3], x[:, 3:6], x[:, 6:])
    np.testing.assert_allclose(pos, forward_reference(skel, x[:, :3], x[:, 3:6], x[:, 6:]), atol=1e-12)
    np.testing.assert_allclose(jac, numeric_jacobian(skel, x), atol=1e-6)


@settings(max_examples=30, deadline=None)
@given(random_tree())
def test_bone_lengths_are_preserved(case):
    skel, x = case
    pos = forward(skel, x[:, :3], x[:, 3:6], x[:, 6:])
    for j in range(1, skel.n_joints):
        d = np.linalg.norm(pos[:, j] - pos[:, skel.parents[j]], axis=-1)
        np.testing.assert_allclose(d, np.linalg.norm(skel.offsets[j]), atol=1e-12)


def test_batch_shapes_broadcast():
    m = em.load_motion(bundled("07_01"))[:6]
    angles = m.angles.reshape(2, 3, -1)
    pos = forward(m.skeleton, m.root_position.reshape(2, 3, 3), m.root_rotation.reshape(2, 3, 3), angles)
    assert pos.shape == (2, 3, len(m.joint_names), 3)
    np.testing.assert_allclose(pos.reshape(6, -1, 3), m.positions())
    # one root pose shared by all frames
    shared = forward(m.skeleton, np.zeros(3), np.zeros(3), m.angles)
    assert shared.shape == (6, len(m.joint_names), 3)


def test_wrong_angle_count_is_a_clear_error():
    m = em.load_motion(bundled("07_01"))[:2]
    with pytest.raises(ValueError, match=r"expected \(\.\.\., 56\)"):
        forward(m.skeleton, m.root_position, m.root_rotation, m.angles[:, :-1])


@pytest.mark.parametrize("scale", [0.0, 1e-9, 1e-5, 3.0])
def test_rotation_vector_joint_near_zero_and_large(scale):
    skel = em.Skeleton(
        ("a", "b", "c"), np.array([-1, 0, 1]), np.array([[0, 0, 0], [0, 1, 0], [0.2, 0.5, 0.1]]), ("zxy", "v", "")
    )
    v = np.array([[0.3, -0.5, 0.8]]) / np.linalg.norm([0.3, -0.5, 0.8]) * scale
    x = np.concatenate([np.zeros((1, 6)), v], axis=1)
    pos, jac = forward_with_jacobian(skel, x[:, :3], x[:, 3:6], x[:, 6:])
    np.testing.assert_allclose(jac, numeric_jacobian(skel, x), atol=1e-8)
    np.testing.assert_allclose(pos, forward_reference(skel, x[:, :3], x[:, 3:6], x[:, 6:]), atol=1e-14)
