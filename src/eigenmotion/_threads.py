"""Small linear algebra on one thread.

numpy's OpenBLAS starts a thread per core for every call, which on the small matrices of
learning (a 72 x 72 eigen-decomposition, a 72 x 1824 SVD) buys nothing and, on a machine whose
cores are busy with other work, costs a wait for a descheduled thread on every call: measured
on a shared two-core machine, 0.4 ms for the eigen-decomposition on one thread against 2 to
150 ms on two. :func:`one_blas_thread` runs a block with OpenBLAS on one thread and restores
its setting after; where OpenBLAS's controls cannot be found (another BLAS, another system)
it does nothing.
"""

from __future__ import annotations

import ctypes
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache

_SETTERS = (
    "scipy_openblas_set_num_threads64_",
    "scipy_openblas_set_num_threads",
    "openblas_set_num_threads64_",
    "openblas_set_num_threads",
)


@cache
def _openblas() -> tuple | None:
    """(get, set) of the OpenBLAS that numpy loaded, or None."""
    import numpy  # noqa: F401  (loads its BLAS)

    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "openblas" in line.lower() and "/" in line}
    except OSError:
        return None
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _SETTERS:
            setter = getattr(lib, name, None)
            getter = getattr(lib, name.replace("set_num", "get_num"), None)
            if setter is not None and getter is not None:
                setter.argtypes, getter.restype = [ctypes.c_int], ctypes.c_int
                return getter, setter
    return None


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """Run the block with OpenBLAS on one thread (no effect where it cannot be set)."""
    controls = _openblas()
    if controls is None:
        yield
        return
    get, set_ = controls
    before = int(get())
    if before == 1:
        yield
        return
    set_(1)
    try:
        yield
    finally:
        set_(before)
