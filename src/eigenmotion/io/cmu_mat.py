"""CMU motion stored as a MATLAB matrix: frames x channels of AMC values in ASF bone order.

This is how the CMU walk/jog data of subject 35 is often shared (``cmu35WalkJog.mat``: ``Y``,
frames of 62 channels, root ``tx ty tz rx ry rz`` first, then each bone's dofs in the order
of the ASF's ``:bonedata``; ``lbls``, a one-hot trial index per frame). Each trial becomes one
:class:`Motion` on the subject's ASF skeleton.
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import scipy.io

from ..errors import MotionFileError
from ..motion import Motion
from ..skeleton import Skeleton
from ._text import lines_of, read_text
from .acclaim import read_asf

# trial numbers of the columns of ``lbls`` in the CMU 35 walk/jog file (trials 18 and 29 are in Ytest)
CMU35_TRIALS = (*range(1, 18), *range(19, 27), 28, *range(30, 35))
CMU35_TEST_TRIALS = (18, 29)


def asf_channel_layout(path: str | Path) -> list[tuple[str, list[str]]]:
    """(bone, dofs) in the order of the ASF's ``:bonedata`` section, as AMC files list values."""
    out: list[tuple[str, list[str]]] = []
    section, name = "", None
    dof: list[str] = []
    for ln in lines_of(read_text(path)):
        w = ln.words
        if w[0].startswith(":"):
            section = w[0].lower()
            continue
        if section != ":bonedata":
            continue
        key = w[0].lower()
        if key == "begin":
            name, dof = None, []
        elif key == "name" and len(w) > 1:
            name = w[1]
        elif key == "dof":
            dof = [d.lower() for d in w[1:]]
        elif key == "end" and name is not None:
            out.append((name, dof))
    return out


def read_cmu_mat(
    path: str | Path,
    asf: str | Path,
    subject: str = "35",
    trial_numbers=CMU35_TRIALS,
    fps: float = 30.0,
    matrix: str = "Y",
    labels: str = "lbls",
) -> list[Motion]:
    """One Motion per trial of a CMU channel matrix (``.mat`` or ``.mat.gz``)."""
    p = Path(path)
    if not p.is_file():
        raise MotionFileError("file not found", p)
    try:
        with gzip.open(p) if p.suffix == ".gz" else p.open("rb") as fh:
            d = scipy.io.loadmat(fh)
    except (OSError, ValueError, NotImplementedError, scipy.io.matlab.MatReadError) as exc:
        raise MotionFileError(f"not a MATLAB file: {exc}", p) from exc
    if matrix not in d or labels not in d:
        raise MotionFileError(
            f"needs matrices {matrix!r} and {labels!r}; has {sorted(k for k in d if not k.startswith('__'))}", p
        )
    y, lab = np.asarray(d[matrix], float), np.asarray(d[labels])
    skel: Skeleton = read_asf(asf)
    layout = asf_channel_layout(asf)
    n_chan = 6 + sum(len(dof) for _, dof in layout)
    if y.shape[1] != n_chan:
        raise MotionFileError(f"{matrix} has {y.shape[1]} channels, the ASF describes {n_chan}", p)
    if not np.all(np.isfinite(y)):
        raise MotionFileError(f"{matrix} holds NaN or inf (first at row {int(np.argwhere(~np.isfinite(y))[0][0])})", p)
    if len(trial_numbers) != lab.shape[1]:
        trial_numbers = tuple(range(1, lab.shape[1] + 1))
    scale = skel.source_unit
    root_axes = skel.root_axes
    cols: list[tuple[int, int]] = []  # (channel, angle index)
    c = 6
    for bone, dof in layout:
        j = skel.index(bone)
        start = int(skel.dof_start[j])
        for k in range(len(dof)):
            cols.append((c + k, start + len(dof) - 1 - k))  # stored in product order: reversed
        c += len(dof)
    trial_of_row = lab.argmax(axis=1)
    motions = []
    for k in range(lab.shape[1]):
        rows = np.flatnonzero(trial_of_row == k)
        if len(rows) < 2:
            continue
        data = y[rows]
        angles = np.zeros((len(rows), skel.n_dofs))
        for ch, idx in cols:
            angles[:, idx] = np.deg2rad(data[:, ch])
        root_rot = np.zeros((len(rows), 3))
        for i, axis in enumerate("xyz"):
            root_rot[:, root_axes.index(axis)] = np.deg2rad(data[:, 3 + i])
        source = f"{p}#{subject}_{trial_numbers[k]:02d}"
        motions.append(Motion(skel, data[:, :3] * scale, root_rot, angles, fps=fps, source=source))
    return motions
