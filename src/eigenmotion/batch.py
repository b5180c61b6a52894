"""Many sequences at once: independent tasks on this process, a local process pool, or a
Dask cluster.

Evaluating or tracking a batch of takes, and retargeting a batch of training trials, is one
independent task per input. :func:`run_tasks` runs them through a
:class:`concurrent.futures.Executor`:

- ``workers=1`` (the default): one after the other in this process;
- ``workers=N``: a local pool of N processes (started fresh, not forked, so that no BLAS or
  numba thread state is copied into them; a script that uses it needs the usual
  ``if __name__ == "__main__":`` guard), each with one BLAS thread; the compiled kernels are
  read from numba's on-disk cache, so a worker does not compile them again;
- ``scheduler="tcp://HOST:PORT"`` (or a ``dask.distributed.Client``): the tasks go to a Dask
  cluster through the client's executor (the optional extra ``cluster``).

Every task runs with BLAS on one thread (the pool's processes already share the cores),
also in this process, so that a batch gives the same numbers however it is run. A task
that raises does not stop the others: its place in the results holds a :class:`TaskFailure`
naming its input and the error. ``progress(done, total, name)`` is told each task as it ends.
"""

from __future__ import annotations

import multiprocessing
import os
import traceback
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from ._threads import one_blas_thread


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised: its input's ``name``, the error in one line and its traceback."""

    name: str
    error: str
    detail: str = ""

    def __str__(self) -> str:
        return f"{self.name}: {self.error}"


@dataclass(frozen=True)
class Task:
    """``fn(*args, **kwargs)`` for the input called ``name``; ``fn`` must be importable (a
    module-level function) to run in another process."""

    name: str
    fn: Callable[..., Any]
    args: tuple = ()
    kwargs: dict | None = None


def _run(task: Task) -> Any:
    """Run one task on one BLAS thread; an exception comes back as a TaskFailure (so that it
    crosses process boundaries whatever it holds)."""
    try:
        with one_blas_thread():
            return task.fn(*task.args, **(task.kwargs or {}))
    except Exception as exc:  # a task's failure is reported, the batch goes on
        message = str(exc).splitlines()[0] if str(exc) else ""
        return TaskFailure(task.name, f"{type(exc).__name__}: {message}".rstrip(": "), traceback.format_exc())


def check_workers(workers: int, scheduler: object | None = None) -> None:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
    if scheduler is not None and workers != 1:
        raise ValueError("give either workers (a local pool) or a scheduler (a Dask cluster), not both")


@contextmanager
def executor(workers: int = 1, scheduler: object | None = None) -> Iterator[Executor | None]:
    """The executor for ``workers`` local processes or a Dask ``scheduler`` (an address or a
    ``dask.distributed.Client``); None for one worker and no scheduler (this process)."""
    check_workers(workers, scheduler)
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError as exc:
            raise RuntimeError(
                "a Dask scheduler needs the optional extra 'cluster': pip install 'eigenmotion[cluster]'"
            ) from exc
        client = scheduler if isinstance(scheduler, Client) else Client(str(scheduler), timeout=30)
        try:
            yield client.get_executor()
        finally:
            if client is not scheduler:
                client.close()
        return
    if workers == 1:
        yield None
        return
    with _one_thread_libraries(), ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        yield pool


ONE_THREAD = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def _one_thread_libraries() -> Iterator[None]:
    """Processes started in the block get one BLAS/OpenMP thread each (unless the user's
    environment says otherwise): with a process per core, more threads only queue (measured:
    8 walks on 2 workers, 18.6 s with the default threads, 5.8 s with one)."""
    before = {name: os.environ.get(name) for name in ONE_THREAD}
    for name, value in before.items():
        if value is None:
            os.environ[name] = "1"
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)


def run_tasks(
    tasks: Sequence[Task],
    workers: int = 1,
    scheduler: object | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> list[Any]:
    """Each task's result (or its :class:`TaskFailure`), in the order of ``tasks``."""
    results: list[Any] = [None] * len(tasks)
    with executor(workers, scheduler) as pool:
        if pool is None:
            for k, task in enumerate(tasks):
                results[k] = _run(task)
                if progress:
                    progress(k + 1, len(tasks), task.name)
            return results
        futures: dict[Future, int] = {pool.submit(_run, task): k for k, task in enumerate(tasks)}
        for done, future in enumerate(as_completed(futures), start=1):
            k = futures[future]
            try:
                results[k] = future.result()
            except Exception as exc:  # the worker itself died (or the task could not be sent)
                results[k] = TaskFailure(tasks[k].name, f"{type(exc).__name__}: {exc}".rstrip(": "))
            if progress:
                progress(done, len(tasks), tasks[k].name)
    return results


def failures(results: Sequence[Any]) -> list[TaskFailure]:
    return [r for r in results if isinstance(r, TaskFailure)]
