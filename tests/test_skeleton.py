"""The joint tree on its own: rest positions without the kinematics, and derived skeletons."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eigenmotion import Skeleton, load_motion
from eigenmotion.kinematics import forward
from eigenmotion.shape import with_offsets
from tests.conftest import bundled


def _zero_pose(skel: Skeleton) -> np.ndarray:
    z = np.zeros((1, 3))
    return forward(skel, z, z, np.zeros((1, skel.n_dofs)))[0]


@pytest.fixture(scope="module")
def asf() -> Skeleton:
    return load_motion(bundled("02_01")).skeleton


@pytest.mark.parametrize(("trial", "convention"), [("02_02", "parent"), ("06_01", "parent"), ("02_01", "own")])
def test_rest_positions_are_forward_kinematics_at_zero_pose(trial, convention):
    skel = load_motion(bundled(trial)).skeleton
    assert skel.convention == convention
    assert np.array_equal(skel.rest_positions(), _zero_pose(skel))


def test_asf_rest_positions_go_through_the_pre_rotations(asf):
    assert not np.allclose(asf.pre_rotations, np.eye(3))
    assert np.array_equal(asf.rest_positions(), _zero_pose(asf))


@pytest.mark.parametrize("convention", ["parent", "own"])
def test_rest_positions_match_forward_for_any_pre_rotations(convention):
    rng = np.random.default_rng(3)
    n = 10
    parents = np.array([-1] + [int(rng.integers(0, j)) for j in range(1, n)])
    axes = ("zyx", "x", "zx", "v", "", "zyx", "y", "v", "xz", "z")
    skel = Skeleton(
        tuple(f"j{k}" for k in range(n)),
        parents,
        rng.normal(size=(n, 3)),
        axes,
        Rotation.random(n, random_state=4).as_matrix(),
        convention=convention,
    )
    assert np.array_equal(skel.rest_positions(), _zero_pose(skel))


def test_replace_keeps_the_other_fields(asf):
    offsets = asf.offsets * 1.01
    changed = asf.replace(offsets=offsets)
    assert np.array_equal(changed.offsets, offsets)
    assert np.array_equal(changed.pre_rotations, asf.pre_rotations)
    assert changed.convention == "own"
    for name in ("names", "joint_axes", "family", "source_unit", "source_root_channels"):
        assert getattr(changed, name) == getattr(asf, name)
    assert np.array_equal(changed.parents, asf.parents) and np.array_equal(changed.limits, asf.limits)
    assert asf.replace(family="other").family == "other" and asf.family != "other"


def test_replace_checks_the_fields_again(asf):
    with pytest.raises(ValueError, match="offsets"):
        asf.replace(offsets=np.zeros((3, 3)))


def test_scaled_scales_the_offsets_and_keeps_the_frames(asf):
    big = asf.scaled(1.5)
    assert np.allclose(big.offsets, 1.5 * asf.offsets)
    assert np.array_equal(big.pre_rotations, asf.pre_rotations) and big.convention == asf.convention
    assert np.allclose(big.rest_positions(), 1.5 * asf.rest_positions())
    assert np.allclose(big.bone_lengths(), 1.5 * asf.bone_lengths())


def test_with_offsets_keeps_pre_rotations_and_convention(asf):
    moved = with_offsets(asf, asf.offsets * 0.9)
    assert np.array_equal(moved.pre_rotations, asf.pre_rotations) and moved.convention == "own"
