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
