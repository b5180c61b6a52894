"""The rotation helpers against scipy's Rotation: conventions, batching and the edge cases."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from eigenmotion.rotations import (
    axis_rotation,
    euler_to_matrix,
    matrix_to_euler,
    rotvec_left_jacobian,
    rotvec_to_matrix,
    skew,
    unwrap_angles,
)

TAIT_BRYAN = ["".join(p) for p in itertools.permutations("xyz")]
RNG_SEED = 11


def random_rotvecs(n, rng):
    """Rotation vectors with angles all over (0, pi), plus the identity and two half turns."""
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    v = axes * rng.uniform(0.0, np.pi, size=(n, 1))
    return np.concatenate([v, np.zeros((1, 3)), [[np.pi, 0.0, 0.0]], np.pi * axes[:1]])


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_axis_rotation_matches_scipy(axis):
    angles = np.linspace(-2 * np.pi, 2 * np.pi, 17).reshape(1, 17)  # includes 0, +-pi/2, +-pi, +-2pi
    got = axis_rotation(axis, angles)
    assert got.shape == (1, 17, 3, 3)
    want = Rotation.from_euler("xyz"[axis], angles[0, :, None]).as_matrix()
    np.testing.assert_allclose(got[0], want, atol=1e-15)
    np.testing.assert_allclose(axis_rotation(axis, 0.0), np.eye(3), atol=0)
    half = -np.ones(3)
    half[axis] = 1.0
    np.testing.assert_allclose(axis_rotation(axis, np.pi), np.diag(half), atol=1e-15)  # a half turn


def test_axis_rotation_acts_on_column_vectors_counter_clockwise():
    ex, ey, ez = np.eye(3)
    np.testing.assert_allclose(axis_rotation(2, np.pi / 2) @ ex, ey, atol=1e-15)
    np.testing.assert_allclose(axis_rotation(0, np.pi / 2) @ ey, ez, atol=1e-15)
    np.testing.assert_allclose(axis_rotation(1, np.pi / 2) @ ez, ex, atol=1e-15)


@pytest.mark.parametrize("axes", ["x", "zy", *TAIT_BRYAN, "zxz", "yxy", "xzx"])
def test_euler_to_matrix_is_the_product_in_order(axes):
    rng = np.random.default_rng(RNG_SEED)
    angles = rng.uniform(-np.pi, np.pi, size=(4, 2, len(axes)))
    got = euler_to_matrix(angles, axes)
    assert got.shape == (4, 2, 3, 3)
    # scipy's upper-case sequences are intrinsic: R = R_a0 @ R_a1 @ R_a2
    want = Rotation.from_euler(axes.upper(), angles.reshape(-1, len(axes))).as_matrix().reshape(4, 2, 3, 3)
    np.testing.assert_allclose(got, want, atol=1e-14)
    product = np.eye(3)
    for k, ax in enumerate(axes):
        product = product @ axis_rotation("xyz".index(ax), angles[1, 0, k])
    np.testing.assert_allclose(got[1, 0], product, atol=1e-14)
    np.testing.assert_allclose(euler_to_matrix(np.zeros(len(axes)), axes), np.eye(3), atol=0)


def test_euler_to_matrix_checks_the_number_of_angles():
    with pytest.raises(ValueError, match="2 components"):
        euler_to_matrix(np.zeros((5, 2)), "xyz")


@pytest.mark.parametrize("axes", TAIT_BRYAN)
def test_matrix_to_euler_inverts_euler_to_matrix(axes):
    rng = np.random.default_rng(RNG_SEED)
    n = 200
    angles = np.column_stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-np.pi, np.pi, n)])
    mats = euler_to_matrix(angles.reshape(4, 50, 3), axes)
    got = matrix_to_euler(mats, axes)
    assert got.shape == (4, 50, 3)
    # the middle angle within (-pi/2, pi/2): the angles themselves come back
    np.testing.assert_allclose(got.reshape(n, 3), angles, atol=1e-12)
    want = Rotation.from_matrix(mats.reshape(n, 3, 3)).as_euler(axes.upper())
    np.testing.assert_allclose(got.reshape(n, 3), want, atol=1e-12)


@pytest.mark.parametrize("axes", TAIT_BRYAN)
def test_matrix_to_euler_of_any_rotation_rebuilds_it(axes):
    """Half turns about each axis, and gimbal lock (middle angle +-pi/2), where the angles are not
    unique: the matrix they give is still the same one."""
    rng = np.random.default_rng(RNG_SEED)
    mats = [rotvec_to_matrix(random_rotvecs(50, rng)), np.stack([axis_rotation(k, np.pi) for k in range(3)])]
    for middle in (np.pi / 2, -np.pi / 2):
        mats.append(euler_to_matrix([[0.3, middle, -1.1], [2.0, middle, 0.5]], axes))
    mats = np.concatenate(mats)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Gimbal lock", UserWarning)
        angles = matrix_to_euler(mats, axes)
    assert np.all(np.abs(angles) <= np.pi + 1e-12)
    np.testing.assert_allclose(euler_to_matrix(angles, axes), mats, atol=1e-12)


@pytest.mark.parametrize("axes", ["zxz", "xy", "xyzx", "xxy"])
def test_matrix_to_euler_needs_three_distinct_axes(axes):
    with pytest.raises(ValueError, match="three distinct axes"):
        matrix_to_euler(np.eye(3), axes)


def test_unwrap_angles_recovers_a_continuous_turn():
    t = np.linspace(0.0, 1.0, 200)
    turning = np.column_stack([0.1 + 5 * np.pi * t, -0.2 - 3 * np.pi * t**2])  # several turns, both ways
    # what a matrix -> Euler conversion gives frame by frame: angles wrapped into (-pi, pi]
    wrapped = np.column_stack([Rotation.from_rotvec(np.outer(a, [0, 0, 1])).as_euler("ZYX")[:, 0] for a in turning.T])
    assert np.abs(np.diff(wrapped, axis=0)).max() > np.pi  # it jumps
    np.testing.assert_allclose(unwrap_angles(wrapped), turning, atol=1e-12)
    np.testing.assert_allclose(unwrap_angles(wrapped.T, axis=1), turning.T, atol=1e-12)
    np.testing.assert_array_equal(unwrap_angles(turning), turning)  # continuous curves are left alone


def test_skew_is_the_cross_product():
    rng = np.random.default_rng(RNG_SEED)
    v, w = rng.normal(size=(2, 6, 4, 3))
    k = skew(v)
    assert k.shape == (6, 4, 3, 3)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", k, w), np.cross(v, w), atol=1e-14)
    np.testing.assert_array_equal(k, -np.swapaxes(k, -1, -2))
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", k, v), 0.0, atol=1e-15)


def test_rotvec_to_matrix_matches_scipy_and_the_exponential():
    rng = np.random.default_rng(RNG_SEED)
    v = random_rotvecs(40, rng)
    got = rotvec_to_matrix(v.reshape(-1, 1, 3))
    assert got.shape == (len(v), 1, 3, 3)
    np.testing.assert_allclose(got[:, 0], Rotation.from_rotvec(v).as_matrix(), atol=1e-14)
    for vi, ri in zip(v, got[:, 0], strict=True):
        np.testing.assert_allclose(ri, expm(skew(vi)), atol=1e-12)
    np.testing.assert_allclose(got[-3, 0], np.eye(3), atol=0)  # the zero vector
    np.testing.assert_allclose(got[-2, 0], np.diag([1.0, -1.0, -1.0]), atol=1e-15)  # pi about x
    n = v[-1] / np.pi  # pi about any axis: 2 n n^T - I
    np.testing.assert_allclose(got[-1, 0], 2 * np.outer(n, n) - np.eye(3), atol=1e-14)


def test_rotvec_to_matrix_double_cover():
    """A rotation by theta about n is the rotation by theta - 2 pi about n (the quaternions q and
    -q); and a half turn about n is the half turn about -n."""
    rng = np.random.default_rng(RNG_SEED)
    q = rng.normal(size=(30, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    r = Rotation.from_quat(q).as_matrix()
    np.testing.assert_allclose(Rotation.from_quat(-q).as_matrix(), r, atol=1e-15)
    v = Rotation.from_quat(q).as_rotvec()
    theta = np.linalg.norm(v, axis=1, keepdims=True)
    other_way = v * (theta - 2 * np.pi) / theta
    np.testing.assert_allclose(rotvec_to_matrix(v), r, atol=1e-14)
    np.testing.assert_allclose(rotvec_to_matrix(other_way), r, atol=1e-13)
    n = v / theta
    np.testing.assert_allclose(rotvec_to_matrix(np.pi * n), rotvec_to_matrix(-np.pi * n), atol=1e-14)


@pytest.mark.parametrize("scale", [0.0, 1e-9, 9.9e-7, 1.01e-6, 1e-3, 1.0, 3.0, np.pi - 1e-6])
def test_left_jacobian_is_the_derivative_of_the_exponential(scale):
    """d exp([v]x) = [J_l(v) dv]x exp([v]x): central differences on both sides of the small-angle
    branch (|v| < 1e-6), up to a half turn."""
    rng = np.random.default_rng(RNG_SEED)
    for direction in rng.normal(size=(3, 3)):
        v = scale * direction / np.linalg.norm(direction)
        jl = rotvec_left_jacobian(v)
        r = rotvec_to_matrix(v)
        eps = 1e-6
        for k in range(3):
            dv = np.zeros(3)
            dv[k] = eps
            d = (rotvec_to_matrix(v + dv) - rotvec_to_matrix(v - dv)) / (2 * eps)
            np.testing.assert_allclose(d @ r.T, skew(jl[:, k]), atol=1e-8)
        np.testing.assert_allclose(jl @ v, v, atol=1e-15)  # the axis itself is unchanged
        np.testing.assert_allclose(rotvec_left_jacobian(-v), jl.T, atol=1e-15)
        np.testing.assert_allclose(jl @ rotvec_left_jacobian(-v).T, jl @ jl, atol=1e-15)


def test_left_jacobian_is_batched_and_continuous_at_the_branch():
    rng = np.random.default_rng(RNG_SEED)
    v = random_rotvecs(20, rng).reshape(-1, 1, 3)
    batched = rotvec_left_jacobian(v)
    assert batched.shape == (len(v), 1, 3, 3)
    for vi, ji in zip(v[:, 0], batched[:, 0], strict=True):
        np.testing.assert_array_equal(ji, rotvec_left_jacobian(vi))
    np.testing.assert_allclose(rotvec_left_jacobian(np.zeros(3)), np.eye(3), atol=0)
    axis = np.array([0.6, 0.0, 0.8])
    below, above = rotvec_left_jacobian(0.999999e-6 * axis), rotvec_left_jacobian(1.000001e-6 * axis)
    # (1 - cos t) / t^2 just above the branch loses about 4 digits to cancellation: 4e-11 here
    np.testing.assert_allclose(below, above, atol=1e-10)
