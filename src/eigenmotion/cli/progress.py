"""Progress bars on stderr, drawn only on a terminal (a log or a pipe gets the result lines alone)."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable

_open = False  # a bar is drawn and its line not ended


def enabled() -> bool:
    """Bars are drawn when stderr is a terminal, or when EIGENMOTION_PROGRESS=1 forces them."""
    forced = os.environ.get("EIGENMOTION_PROGRESS")
    if forced is not None:
        return forced not in ("", "0")
    return sys.stderr.isatty()


def bar(label: str, min_interval: float = 0.1) -> Callable[..., None]:
    """A callback ``report(done, total, *_)`` drawing ``label [####....] done/total``."""
    last = [0.0]

    def report(done: int, total: int, *_: object) -> None:
        global _open
        if not enabled():
            return
        now = time.monotonic()
        if done < total and now - last[0] < min_interval:
            return
        last[0] = now
        width = 30
        filled = int(width * min(done, total) / max(total, 1))
        sys.stderr.write(f"\r{label} [{'#' * filled}{'.' * (width - filled)}] {done}/{total}")
        _open = done < total
        if not _open:
            sys.stderr.write("\n")
        sys.stderr.flush()

    return report


def close_open_bar() -> None:
    """End the line of a bar that was interrupted, so that the next message starts a line."""
    global _open
    if _open:
        sys.stderr.write("\n")
        sys.stderr.flush()
        _open = False


def counted(items, label: str):
    """Iterate over ``items`` (a sized sequence) with a bar counting them."""
    report = bar(label)
    items = list(items)
    report(0, len(items))
    for i, item in enumerate(items):
        yield item
        report(i + 1, len(items))
