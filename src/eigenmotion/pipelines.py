"""From files to results: the library's steps joined to its readers.

:mod:`eigenmotion.models` learns from :class:`~eigenmotion.Motion` objects and knows nothing
of files; here folders are searched for motion files and each file is read (by
:func:`eigenmotion.load_motion`) as learning reaches it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from .batch import Task, TaskFailure, run_tasks
from .cache import prepare_cached
from .io import find_motion_files, load_motion
from .models import LearnReport, MotionModel
from .models.training import PreparedTrial, learn_motions
from .motion import Motion

__all__ = ["learn"]


def learn(
    sources: Sequence[str | Path | Motion | tuple[str, str | Path | Motion]],
    activity: str,
    *,
    workers: int = 1,
    scheduler: object | None = None,
    **options,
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
        ``n_components``, ``progress``, ``key_frames``, ``native``, ``mirror``,
        ``keep_outliers``...). A file that cannot be read is skipped with a warning, like a
        trial without a cycle. Retargeted trials are kept in the on-disk cache of
        :mod:`eigenmotion.cache` (``$EIGENMOTION_CACHE`` moves it or turns it off), so that
        learning again from the same files skips reading and retargeting them.
    workers, scheduler
        Read and retarget the files as independent tasks (:mod:`eigenmotion.batch`): on
        ``workers`` local processes or a Dask ``scheduler``; the model is the same.

    Raises
    ------
    MotionFileError
        For a path that does not exist.
    """
    trials: list[tuple[str, Path | Motion]] = []
    for src in sources:
        label, item = src if isinstance(src, tuple) else (activity, src)
        trials.extend([(label, item)] if isinstance(item, Motion) else [(label, f) for f in find_motion_files([item])])
    if not options.get("native"):
        options.setdefault("prepare", prepare_cached)
        if workers > 1 or scheduler is not None:
            options["prepare"] = _prepared_by_tasks(trials, options["prepare"], workers, scheduler)
    return learn_motions(trials, activity, read=load_motion, **options)


def _prepared_by_tasks(trials, prepare, workers: int, scheduler: object | None):
    """``prepare`` of every file of ``trials`` run as tasks, looked up as learning reaches each; a
    file whose task failed is prepared again here, so that its error is the one learning
    reports (and skips the file for)."""
    files = [item for _, item in trials if not isinstance(item, Motion)]
    results = run_tasks([Task(Path(f).name, prepare, (f,)) for f in files], workers, scheduler)
    done = {str(f): r for f, r in zip(files, results, strict=True) if not isinstance(r, TaskFailure)}

    def lookup(item: Path | Motion) -> PreparedTrial:
        if isinstance(item, Motion) or str(item) not in done:
            return prepare(item)
        return done[str(item)]

    return lookup
