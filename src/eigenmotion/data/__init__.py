"""The motion capture that ships with eigenmotion: a curated subset of the CMU database.

The data used here was obtained from mocap.cs.cmu.edu. The database was created with funding
from NSF EIA-0196217. CMU states that it is free for all uses.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

CREDIT = (
    "Motion capture from the CMU Graphics Lab Motion Capture Database (mocap.cs.cmu.edu), "
    "created with funding from NSF EIA-0196217."
)


@dataclass(frozen=True)
class Trial:
    """One bundled trial: ``name`` like ``"07_01"``, its file, family, subject and activity."""

    name: str
    path: Path
    family: str
    subject: str
    activity: str


def root() -> Path:
    """Folder of the bundled mocap files."""
    return Path(str(resources.files(__package__) / "mocap"))


def trials() -> list[Trial]:
    """Every bundled trial, from ``catalogue.csv``."""
    base = root()
    with (base / "catalogue.csv").open(newline="") as fh:
        return [
            Trial(r["trial"], base / r["file"], r["family"], r["subject"], r["activity"]) for r in csv.DictReader(fh)
        ]


def trial(name: str) -> Trial:
    """A bundled trial by name (``"07_01"``)."""
    for t in trials():
        if t.name == name:
            return t
    raise KeyError(f"no bundled trial {name!r}; available: {', '.join(t.name for t in trials())}")


def select(activity: str | None = None, family: str | None = None, subjects=None, exclude=()) -> list[Trial]:
    """Bundled trials filtered by activity, family and subject."""
    out = []
    for t in trials():
        if activity is not None and t.activity != activity:
            continue
        if family is not None and t.family != family:
            continue
        if subjects is not None and t.subject not in subjects:
            continue
        if t.name in exclude or t.subject in exclude:
            continue
        out.append(t)
    return out


def subject35_walks_and_jogs() -> list[tuple[str, object]]:
    """CMU subject 35's walks and jogs at 30 fps (``cmu35WalkJog.mat``), as (activity, Motion).

    Trials 17-26 are jogs (labelled ``run``), the others walks; 18 and 29 are not in the file.
    """
    from ..io.cmu_mat import CMU35_TRIALS, read_cmu_mat

    motions = read_cmu_mat(root() / "cmu35WalkJog.mat", root() / "asf_amc" / "35" / "35.asf.gz")
    jogs = set(range(17, 27))
    return [("run" if n in jogs else "walk", m) for n, m in zip(CMU35_TRIALS, motions, strict=True)]
