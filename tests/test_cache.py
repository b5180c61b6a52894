"""The on-disk cache of retargeted trials: same models, never stale, moved or off by its variable."""

from __future__ import annotations

import gzip
import shutil

import numpy as np
import pytest

from eigenmotion import data
from eigenmotion.cache import CACHE_ENV, cache_dir, prepare_cached
from eigenmotion.models import prepare_trial
from eigenmotion.pipelines import learn

TRIALS = ("07_01", "08_01")


def _same_model(a, b) -> None:
    np.testing.assert_array_equal(a.pca.mean_, b.pca.mean_)
    np.testing.assert_array_equal(a.pca.eigen_motions_, b.pca.eigen_motions_)
    np.testing.assert_array_equal(a.pca.eigenvalues_, b.pca.eigenvalues_)
    np.testing.assert_array_equal(a.skeleton.offsets, b.skeleton.offsets)
    np.testing.assert_array_equal(a.root_velocity, b.root_velocity)
    assert a.training == b.training


def test_a_model_from_the_cache_is_the_model_without_it(tmp_path, monkeypatch):
    paths = [data.trial(n).path for n in TRIALS]
    monkeypatch.setenv(CACHE_ENV, "off")
    assert cache_dir() is None
    plain, _ = learn(paths, "walk")
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "cache"))
    cold, _ = learn(paths, "walk")  # fills the cache
    entries = sorted((tmp_path / "cache" / "trials").glob("*.npz"))
    assert len(entries) == len(paths)
    warm, _ = learn(paths, "walk")  # reads it
    _same_model(plain, cold)
    _same_model(plain, warm)
    assert sorted((tmp_path / "cache" / "trials").glob("*.npz")) == entries


def test_the_cache_is_off_moved_or_default_by_its_variable(tmp_path, monkeypatch):
    for off in ("off", "0", "", "no"):
        monkeypatch.setenv(CACHE_ENV, off)
        assert cache_dir() is None
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "elsewhere"))
    assert cache_dir() == tmp_path / "elsewhere"
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "eigenmotion"
    monkeypatch.setenv(CACHE_ENV, "off")
    prepare_cached(data.trial("07_01").path)
    assert not (tmp_path / "xdg").exists()


def test_a_changed_file_is_never_read_from_the_cache(tmp_path):
    folder = tmp_path / "cache"
    path = tmp_path / "walk.bvh"
    shutil.copy(data.trial("08_01").path, tmp_path / "walk.bvh.gz")
    path.write_bytes(gzip.decompress((tmp_path / "walk.bvh.gz").read_bytes()))
    first = prepare_cached(path, folder)
    again = prepare_cached(path, folder)
    np.testing.assert_array_equal(first.motion.angles, again.motion.angles)
    assert again.motion.source == str(path)
    # the same bytes elsewhere come from the cache under their own name
    other = tmp_path / "copy.bvh"
    other.write_bytes(path.read_bytes())
    assert prepare_cached(other, folder).motion.source == str(other)
    assert len(list((folder / "trials").glob("*.npz"))) == 1
    # a file that changes is prepared again: one more entry, the new motion
    lines = path.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    lines = lines[: start + 150]  # fewer frames
    lines[start - 2] = "Frames: 150"
    path.write_text("\n".join(lines) + "\n")
    changed = prepare_cached(path, folder)
    assert len(list((folder / "trials").glob("*.npz"))) == 2
    expected = prepare_trial(__import__("eigenmotion").load_motion(path))
    np.testing.assert_array_equal(changed.motion.angles, expected.motion.angles)
    assert len(changed.motion) < len(first.motion)


def test_a_damaged_entry_is_prepared_again(tmp_path):
    folder = tmp_path / "cache"
    path = data.trial("07_01").path  # an AMC: its ASF is part of the key
    first = prepare_cached(path, folder)
    (entry,) = (folder / "trials").glob("*.npz")
    entry.write_bytes(b"not an npz")
    again = prepare_cached(path, folder)
    np.testing.assert_array_equal(first.motion.angles, again.motion.angles)
    assert entry.stat().st_size > 1000


@pytest.mark.parametrize("name", ["07_01"])
def test_motions_given_as_objects_are_cached_too(tmp_path, name):
    from eigenmotion import load_motion

    motion = load_motion(data.trial(name).path)
    first = prepare_cached(motion, tmp_path)
    again = prepare_cached(motion, tmp_path)
    np.testing.assert_array_equal(first.motion.angles, again.motion.angles)
    assert again.motion.source == motion.source and again.trimmed == first.trimmed
    assert len(list((tmp_path / "trials").glob("*.npz"))) == 1
