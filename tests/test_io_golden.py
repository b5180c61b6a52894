"""Golden files: hand-written ASF/AMC/BVH with positions worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import eigenmotion as em
from eigenmotion.glossary import METRES_PER_INCH

UNIT = METRES_PER_INCH / 0.45


def test_tiny_bvh_positions_by_hand(tiny_dir):
    m = em.load_motion(tiny_dir / "tiny.bvh")
    assert m.joint_names == ["Hips", "Knee", "Knee_end", "Spine", "Spine_end"]
    assert m.fps == pytest.approx(25.0)
    assert len(m) == 2
    p = m.positions()
    np.testing.assert_allclose(p[0], [[0, 1, 0], [0, 0.5, 0], [0, 0, 0], [0, 1.3, 0], [0, 1.7, 0.1]], atol=1e-12)
    # frame 2: root R = Rz(0) Rx(90) Ry(90), at (0.1, 1, 0)
    expected = [[0.1, 1, 0], [0.1, 1, -0.5], [0.1, 1, -1.0], [0.1, 1, 0.3], [0.2, 1, 0.7]]
    np.testing.assert_allclose(p[1], expected, atol=1e-12)


def test_tiny_asf_units_and_hand_positions(tiny_dir):
    m = em.load_motion(tiny_dir / "tiny.amc")  # finds tiny.asf: the only .asf in the folder
    assert m.joint_names == ["root", "lfemur", "ltibia", "spine"]
    assert m.skeleton.n_dofs == 4
    np.testing.assert_allclose(m.skeleton.bone_lengths()[1:], [9 * UNIT, 9 * UNIT, 4.5 * UNIT])
    p = m.positions()
    root = np.array([0, 18 * UNIT, 0])
    np.testing.assert_allclose(
        p[0], [root, root - [0, 9 * UNIT, 0], root - [0, 18 * UNIT, 0], root + [0, 4.5 * UNIT, 0]]
    )
    # frame 2, computed with scipy from the Acclaim definition L = C M C^-1, C = Rz(20 deg)
    c = Rotation.from_euler("z", 20, degrees=True)
    root_r = Rotation.from_euler("y", 90, degrees=True)
    femur = root_r * c * Rotation.from_euler("x", -90, degrees=True) * c.inv()
    tibia = femur * c * Rotation.from_euler("x", 90, degrees=True) * c.inv()
    knee = root + femur.apply([0, -9 * UNIT, 0])
    foot = knee + tibia.apply([0, -9 * UNIT, 0])
    np.testing.assert_allclose(p[1, 1], knee, atol=1e-12)
    np.testing.assert_allclose(p[1, 2], foot, atol=1e-12)
    # limits are stored in product order (rz, ry, rx) and radians
    np.testing.assert_allclose(np.rad2deg(m.skeleton.limits[:3]), [[-60, 70], [-70, 70], [-160, 20]])


def test_explicit_skeleton_argument(tiny_dir):
    skel = em.io.read_asf(tiny_dir / "tiny.asf")
    a = em.load_motion(tiny_dir / "tiny.amc", skeleton=skel)
    b = em.load_motion(tiny_dir / "tiny.amc", skeleton=tiny_dir / "tiny.asf")
    np.testing.assert_array_equal(a.positions(), b.positions())


def test_gzip_transparent(tmp_path, tiny_dir):
    import gzip

    (tmp_path / "t.bvh.gz").write_bytes(gzip.compress((tiny_dir / "tiny.bvh").read_bytes()))
    np.testing.assert_array_equal(
        em.load_motion(tmp_path / "t.bvh.gz").positions(), em.load_motion(tiny_dir / "tiny.bvh").positions()
    )


@pytest.mark.parametrize("unit,scale", [("m", 1.0), ("mm", 1e-3), (0.5, 0.5)])
def test_bvh_explicit_units(tiny_dir, unit, scale):
    m = em.load_motion(tiny_dir / "tiny.bvh", unit=unit)
    np.testing.assert_allclose(m.positions()[0, 4], np.array([0, 170, 10]) * scale)
