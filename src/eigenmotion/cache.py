"""Retargeted trials kept on disk, so that learning again from the same files is quick.

Reading a motion file and retargeting it onto the canonical body model is most of the time
learning takes; its result depends only on the file's bytes (with an AMC, its ASF's too) and
on eigenmotion's code. :func:`prepare_cached` keeps each result in one ``.npz`` under
:func:`cache_dir`, named by a hash of exactly those: the bytes, the version of the package,
numpy and numba, and the source code of every module the result comes from (readers,
skeletons, kinematics, retargeting, trial preparation). A file that changes, or code that
changes, gives another name, so an entry is never stale; old entries are simply not read
again (delete the folder to reclaim the space).

Where: ``$EIGENMOTION_CACHE`` when set (``off``, ``0``, ``no`` or an empty value turn the
cache off), else ``$XDG_CACHE_HOME/eigenmotion``, else ``~/.cache/eigenmotion``. A folder that
cannot be written only means nothing is kept.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from functools import cache
from pathlib import Path

import numpy as np

from . import __version__
from .errors import MotionFileError
from .io import find_asf, load_motion
from .models.training import PreparedTrial, prepare_trial
from .motion import Motion
from .retarget.canonical import canonical_skeleton

CACHE_ENV = "EIGENMOTION_CACHE"
OFF = {"", "0", "off", "no", "false", "none"}
FORMAT = 1
# the modules a prepared trial comes from, relative to the package
_SOURCES = (
    "io",
    "kinematics",
    "retarget",
    "cache.py",
    "errors.py",
    "motion.py",
    "rotations.py",
    "skeleton.py",
    "models/training.py",
)


def cache_dir() -> Path | None:
    """The folder that holds the cached trials, or None when the cache is off."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return None if value.strip().lower() in OFF else Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "eigenmotion"


@cache
def code_version() -> str:
    """A hash of the versions and the source code that a prepared trial depends on."""
    import numba

    h = hashlib.sha256(f"{FORMAT} {__version__} {np.__version__} {numba.__version__}".encode())
    root = Path(__file__).parent
    for name in _SOURCES:
        part = root / name
        for f in sorted(part.rglob("*.py")) if part.is_dir() else [part]:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()


def _file_key(path: Path) -> str | None:
    """The key of a motion file's prepared trial (its bytes and its ASF's), None when unreadable."""
    h = hashlib.sha256(code_version().encode())
    try:
        h.update(path.read_bytes())
        name = path.name.lower()
        if name.endswith((".amc", ".amc.gz")):
            h.update(find_asf(path).read_bytes())
    except (OSError, MotionFileError):
        return None  # reading it will say what is wrong
    return h.hexdigest()


def _motion_key(motion: Motion) -> str:
    sk = motion.skeleton
    h = hashlib.sha256(code_version().encode())
    h.update(json.dumps([sk.names, sk.joint_axes, sk.convention, sk.family, motion.fps, motion.source]).encode())
    for a in (sk.parents, sk.offsets, sk.pre_rotations, sk.limits, motion.root_position, motion.root_rotation):
        h.update(np.ascontiguousarray(a if a is not None else np.zeros(0)).tobytes())
    h.update(np.ascontiguousarray(motion.angles).tobytes())
    return h.hexdigest()


def _load(entry: Path, source: str | None) -> PreparedTrial | None:
    try:
        with np.load(entry, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            skel = canonical_skeleton().replace(offsets=z["offsets"])
            motion = Motion(skel, z["root_position"], z["root_rotation"], z["angles"], meta["fps"], source)
            return PreparedTrial(motion, meta["family"], meta["retarget_mm"], int(meta["trimmed"]))
    except (OSError, KeyError, ValueError, TypeError, EOFError, zipfile.BadZipFile):
        return None  # not there, or damaged: prepared again and written anew


def _store(entry: Path, prep: PreparedTrial) -> None:
    mo = prep.motion
    meta = {"fps": mo.fps, "family": prep.family, "retarget_mm": prep.retarget_mm, "trimmed": prep.trimmed}
    try:
        entry.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=entry.parent, prefix=".part-", suffix=".npz")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(
                    fh,
                    meta=np.array(json.dumps(meta)),
                    offsets=mo.skeleton.offsets,
                    root_position=mo.root_position,
                    root_rotation=mo.root_rotation,
                    angles=mo.angles,
                )
            os.replace(tmp, entry)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except OSError:
        pass  # a cache that cannot be written keeps nothing


def prepare_cached(item: Path | Motion, root: Path | str | None = "default") -> PreparedTrial:
    """:func:`~eigenmotion.models.prepare_trial` of a motion file (read with
    :func:`eigenmotion.load_motion`) or of a Motion, through the cache in ``root`` (by default
    :func:`cache_dir`; None: no cache). The result is the same either way, bit for bit."""
    folder = cache_dir() if root == "default" else (None if root is None else Path(root))
    if isinstance(item, Motion):
        key = _motion_key(item) if folder is not None else None
        source = item.source
    else:
        key = _file_key(Path(item)) if folder is not None else None
        source = str(item)
    entry = None if key is None or folder is None else folder / "trials" / f"{key}.npz"
    if entry is not None:
        hit = _load(entry, source)
        if hit is not None:
            return hit
    prep = prepare_trial(item if isinstance(item, Motion) else load_motion(item))
    if entry is not None and prep.motion.skeleton.family == "canonical":
        _store(entry, prep)
    return prep
