"""BVH written by eigenmotion reads back to the same positions; ASF/AMC -> BVH keeps every joint."""

from __future__ import annotations

import numpy as np
import pytest

import eigenmotion as em
from tests.conftest import bundled


def _bvh_point_of(asf: em.Motion, back: em.Motion, j: int) -> int:
    """Index in the BVH of ASF point j (a bone's distal end): a child joint's origin or '<bone>_end'."""
    kids = asf.skeleton.children[j]
    name = asf.joint_names[kids[0]] if kids else f"{asf.joint_names[j]}_end"
    return back.joint_names.index(name)


@pytest.mark.parametrize("trial", ["07_03", "64_02", "64_08"])
def test_bvh_roundtrip(tmp_path, trial):
    m = em.load_motion(bundled(trial))[:40]
    out = em.write_bvh(m, tmp_path / "out.bvh")
    back = em.load_motion(out)
    assert back.joint_names == m.joint_names
    assert np.abs(back.positions() - m.positions()).max() <= 1e-6


@pytest.mark.parametrize("trial", ["07_01", "35_01"])
def test_asf_to_bvh_keeps_every_joint(tmp_path, trial):
    m = em.load_motion(bundled(trial))[:60]
    back = em.load_motion(em.write_bvh(m, tmp_path / "conv.bvh"))
    p, q = m.positions(), back.positions()
    for j in range(len(m.joint_names)):
        k = 0 if j == 0 else _bvh_point_of(m, back, j)
        assert np.abs(p[:, j] - q[:, k]).max() <= 1e-6, m.joint_names[j]


def test_writer_replaces_atomically(tmp_path, tiny_dir):
    target = tmp_path / "keep.bvh"
    target.write_text("user data")
    m = em.load_motion(tiny_dir / "tiny.bvh")
    em.write_bvh(m, target)
    assert em.load_motion(target).joint_names == m.joint_names
    assert not list(tmp_path.glob("*.tmp"))


def test_cmu_matrix_reader_equals_the_amc_every_fourth_frame():
    from eigenmotion import data
    from eigenmotion.io.cmu_mat import read_cmu_mat

    motions = read_cmu_mat(data.root() / "cmu35WalkJog.mat", data.trial("35_01").path.parent / "35.asf.gz")
    assert len(motions) == 31 and motions[0].source.endswith("#35_01") and motions[0].fps == 30.0
    amc = em.load_motion(bundled("35_01")).positions()[::4]
    mat = motions[0].positions()
    n = min(len(amc), len(mat))
    assert n > 80
    assert np.abs(amc[:n] - mat[:n]).max() < 1e-9
    labels = [a for a, _ in data.subject35_walks_and_jogs()]
    assert labels.count("run") == 9 and labels.count("walk") == 22


def test_cmu_matrix_bad_input(tmp_path, tiny_dir):
    from eigenmotion import MotionFileError
    from eigenmotion.io.cmu_mat import read_cmu_mat

    p = tmp_path / "x.mat"
    p.write_bytes(b"nothing")
    with pytest.raises(MotionFileError, match="not a MATLAB file"):
        read_cmu_mat(p, tiny_dir / "tiny.asf")
