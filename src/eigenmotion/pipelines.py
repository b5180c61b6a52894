"""From files to results: the library's steps joined to its readers.

:mod:`eigenmotion.models` learns from :class:`~eigenmotion.Motion` objects and knows nothing
of files; here folders are searched for motion files and each file is read (by
:func:`eigenmotion.load_motion`) as learning reaches it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .io import find_motion_files, load_motion
from .models import LearnReport, MotionModel
from .models.training import learn_motions
from .motion import Motion

__all__ = ["learn"]


def learn(
    sources: Sequence[str | Path | Motion | tuple[str, str | Path | Motion]], activity: str, **options
) -> tuple[MotionModel, LearnReport]:
    """Learn a motion model from motion-capture files or folders (or Motions already loaded).

    Parameters
    ----------
    sources : paths or Motions, or (label, path-or-Motion) pairs
        BVH / AMC files, folders of them (searched recursively), or motions already loaded
        (e.g. by :func:`eigenmotion.io.read_cmu_mat`). A label names the activity of its trials
        in a multi-activity model (``activity="walk+run"``); a folder's label is that of each
        of its files.
    activity : str
        ``walk``, ``run``, ``golf``, ``walk+run``...
    **options
        As :func:`eigenmotion.models.learn_motions` (``n_samples``, ``variance``,
        ``n_components``, ``progress``, ``key_frames``, ``native``, ``mirror``...). A file that
        cannot be read is skipped with a warning, like a trial without a cycle.

    Raises
    ------
    MotionFileError
        For a path that does not exist.
    """
    trials: list[tuple[str, Path | Motion]] = []
    for src in sources:
        label, item = src if isinstance(src, tuple) else (activity, src)
        trials.extend([(label, item)] if isinstance(item, Motion) else [(label, f) for f in find_motion_files([item])])
    return learn_motions(trials, activity, read=load_motion, **options)
