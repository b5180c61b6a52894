from __future__ import annotations

from pathlib import Path

import pytest

from eigenmotion import data

DATA = Path(__file__).parent / "data"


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
