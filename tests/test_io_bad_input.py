"""Bad files get one documented exception type that names the file and the line."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import eigenmotion as em
from eigenmotion import MotionFileError


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _bvh(tiny_dir) -> str:
    return (tiny_dir / "tiny.bvh").read_text()


def test_error_is_a_value_error():
    assert issubclass(MotionFileError, ValueError)


def test_missing_file(tmp_path):
    with pytest.raises(MotionFileError, match="not found"):
        em.load_motion(tmp_path / "nope.bvh")


def test_unknown_suffix(tmp_path):
    with pytest.raises(MotionFileError, match="unknown motion file type"):
        em.load_motion(_write(tmp_path, "a.txt", "x"))


def test_bvh_truncated(tmp_path, tiny_dir):
    text = _bvh(tiny_dir)
    p = _write(tmp_path, "t.bvh", text[: text.index("MOTION")])
    with pytest.raises(MotionFileError, match=r"t\.bvh:\d+: .*end of file"):
        em.load_motion(p)


def test_bvh_wrong_frame_count(tmp_path, tiny_dir):
    p = _write(tmp_path, "t.bvh", _bvh(tiny_dir).replace("Frames: 2", "Frames: 3"))
    with pytest.raises(MotionFileError, match=r"t\.bvh:29: Frames: 3 .* needs 30 values, the file holds 20"):
        em.load_motion(p)


def test_bvh_non_numeric_names_line(tmp_path, tiny_dir):
    p = _write(tmp_path, "t.bvh", _bvh(tiny_dir).replace("10 100 0", "10 abc 0"))
    with pytest.raises(MotionFileError, match=r"t\.bvh:29: frame 2 channel 2: 'abc' is not a number"):
        em.load_motion(p)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_bvh_nan_inf(tmp_path, tiny_dir, bad):
    p = _write(tmp_path, "t.bvh", _bvh(tiny_dir).replace("10 100 0", f"10 {bad} 0"))
    with pytest.raises(MotionFileError, match=r"t\.bvh:29: .*not finite"):
        em.load_motion(p)


def test_bvh_bad_offset(tmp_path, tiny_dir):
    p = _write(tmp_path, "t.bvh", _bvh(tiny_dir).replace("OFFSET 0 -50 0", "OFFSET 0 x 0", 1))
    with pytest.raises(MotionFileError, match=r"t\.bvh:8: OFFSET: 'x' is not a number"):
        em.load_motion(p)


def test_bvh_unknown_channel(tmp_path, tiny_dir):
    p = _write(tmp_path, "t.bvh", _bvh(tiny_dir).replace("CHANNELS 1 Xrotation", "CHANNELS 1 Wrotation"))
    with pytest.raises(MotionFileError, match=r"t\.bvh:9: unknown channel 'Wrotation'"):
        em.load_motion(p)


def _asf_amc(tmp_path, tiny_dir, asf_edit=None, amc_edit=None):
    asf = (tiny_dir / "tiny.asf").read_text()
    amc = (tiny_dir / "tiny.amc").read_text()
    if asf_edit:
        asf = asf.replace(*asf_edit)
    if amc_edit:
        amc = amc.replace(*amc_edit)
    _write(tmp_path, "tiny.asf", asf)
    return _write(tmp_path, "tiny_01.amc", amc)


def test_amc_bone_missing_from_asf(tmp_path, tiny_dir):
    p = _asf_amc(tmp_path, tiny_dir, amc_edit=("ltibia 90", "rtibia 90"))
    with pytest.raises(MotionFileError, match=r"tiny_01\.amc:11: bone 'rtibia' is not in the skeleton"):
        em.load_motion(p)


def test_amc_wrong_value_count(tmp_path, tiny_dir):
    p = _asf_amc(tmp_path, tiny_dir, amc_edit=("lfemur -90 0 0", "lfemur -90 0"))
    with pytest.raises(MotionFileError, match=r"tiny_01\.amc:10: bone 'lfemur' needs 3 values, got 2"):
        em.load_motion(p)


def test_amc_truncated_frame(tmp_path, tiny_dir):
    p = _asf_amc(tmp_path, tiny_dir, amc_edit=("ltibia 90\n", ""))
    with pytest.raises(MotionFileError, match=r"tiny_01\.amc:8: frame 2 .* lacks bone 'ltibia'"):
        em.load_motion(p)


def test_amc_nan(tmp_path, tiny_dir):
    p = _asf_amc(tmp_path, tiny_dir, amc_edit=("ltibia 90", "ltibia nan"))
    with pytest.raises(MotionFileError, match=r"tiny_01\.amc:11: .*not finite"):
        em.load_motion(p)


def test_amc_without_asf(tmp_path, tiny_dir):
    p = _write(tmp_path, "99_01.amc", (tiny_dir / "tiny.amc").read_text())
    with pytest.raises(MotionFileError, match=r"99_01\.amc: no ASF skeleton found .*99\.asf"):
        em.load_motion(p)


def test_asf_hierarchy_names_unknown_bone(tmp_path, tiny_dir):
    p = _asf_amc(tmp_path, tiny_dir, asf_edit=("lfemur ltibia\n", "lfemur ltibia lfoot\n"))
    with pytest.raises(MotionFileError, match="lfoot"):
        em.load_motion(p)


def test_asf_bad_length(tmp_path, tiny_dir):
    p = _asf_amc(tmp_path, tiny_dir, asf_edit=("length 9\n", "length nine\n"))
    with pytest.raises(MotionFileError, match=r"tiny\.asf:20: length: 'nine' is not a number"):
        em.load_motion(p)


def test_non_utf8_comment_is_fine(tmp_path, tiny_dir):
    """Stray Latin-1 bytes, in an ASF comment or a BVH joint name, neither fail nor change the motion."""
    p = tmp_path / "latin.amc"
    asf = (tiny_dir / "tiny.asf").read_bytes().replace(b"# a hand", b"# \xe9\xff hand")
    (tmp_path / "latin.asf").write_bytes(asf)
    p.write_bytes((tiny_dir / "tiny.amc").read_bytes())
    latin, clean = em.load_motion(p), em.load_motion(tiny_dir / "tiny.amc")
    assert len(latin) == 2 and latin.skeleton.names == clean.skeleton.names
    np.testing.assert_array_equal(latin.positions(), clean.positions())
    raw = (tiny_dir / "tiny.bvh").read_bytes().replace(b"JOINT Knee", b"JOINT Kn\xe9e", 1)
    (tmp_path / "latin.bvh").write_bytes(raw)
    bvh = em.load_motion(tmp_path / "latin.bvh")
    assert bvh.skeleton.names[1] == "Kn\ufffde"  # the stray byte read as U+FFFD
    np.testing.assert_array_equal(bvh.positions(), em.load_motion(tiny_dir / "tiny.bvh").positions())


# ------------------------------------------------------------------ fuzzing
_ALPHABET = st.sampled_from(list("0123456789 .-e{}\n\tnaifXYZ") + ["JOINT", "End Site", "OFFSET", "CHANNELS 3"])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzz_bvh_mutations_never_crash(tmp_path, tiny_dir, data):
    text = _bvh(tiny_dir)
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 12)))
        text = text[:i] + "".join(data.draw(st.lists(_ALPHABET, max_size=3))) + text[j:]
    p = _write(tmp_path, "f.bvh", text)
    try:
        m = em.load_motion(p)
    except MotionFileError as exc:
        assert "f.bvh" in str(exc)
    else:
        assert m.positions().shape == (len(m), len(m.joint_names), 3)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_fuzz_asf_amc_mutations_never_crash(tmp_path, tiny_dir, data):
    asf = (tiny_dir / "tiny.asf").read_text()
    amc = (tiny_dir / "tiny.amc").read_text()
    which = data.draw(st.booleans())
    text = asf if which else amc
    for _ in range(data.draw(st.integers(1, 3))):
        i = data.draw(st.integers(0, len(text)))
        j = data.draw(st.integers(i, min(len(text), i + 10)))
        text = (
            text[:i]
            + data.draw(st.text(st.sampled_from(list("0123456789 .-(){}\nrxyzabegin:end")), max_size=4))
            + text[j:]
        )
    _write(tmp_path, "f.asf", text if which else asf)
    p = _write(tmp_path, "f_01.amc", amc if which else text)
    try:
        m = em.load_motion(p)
    except MotionFileError as exc:
        assert "f.asf" in str(exc) or "f_01.amc" in str(exc)
    else:
        assert m.positions().shape[0] == len(m)
