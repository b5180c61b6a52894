from __future__ import annotations

from pathlib import Path

import pytest

from eigenmotion import data

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="session", autouse=True)
def _trial_cache(tmp_path_factory):
    """The tests keep their retargeted trials in a folder of their own (``EIGENMOTION_CACHE``),
    inherited by the commands they run, never in the user's cache."""
    import os

    from eigenmotion.cache import CACHE_ENV

    before = os.environ.get(CACHE_ENV)
    os.environ[CACHE_ENV] = str(tmp_path_factory.mktemp("trial-cache"))
    yield
    if before is None:
        os.environ.pop(CACHE_ENV, None)
    else:
        os.environ[CACHE_ENV] = before


@pytest.fixture(scope="session")
def tiny_dir() -> Path:
    return DATA


def bundled(name: str) -> Path:
    return data.trial(name).path


def residual_jacobian_fd(fun, s, eps: float = 1e-6):
    """Central differences of the residuals of ``fun(s, with_jac) -> (r, J)``, (n_r, len(s))."""
    import numpy as np

    cols = []
    for k in range(len(s)):
        d = np.zeros(len(s))
        d[k] = eps
        cols.append((fun(s + d, False)[0] - fun(s - d, False)[0]) / (2 * eps))
    return np.stack(cols, axis=1)
