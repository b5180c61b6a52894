"""Entry point of the ``eigenmotion`` command."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from ..errors import MotionFileError
from . import commands


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("eigenmotion")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage error reported as one line that names the option (the usage
    itself is one ``--help`` away)."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="eigenmotion",
        description="Learn motion models from motion capture and track people in 3D with them.",
    )
    parser.add_argument("--version", action="version", version=f"eigenmotion {_version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for register in commands.REGISTRY:
        register(sub)
    return parser


def _error(message: str) -> int:
    print(f"eigenmotion: error: {' '.join(str(message).split())}", file=sys.stderr)
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command. Exit codes: 0 done, 2 bad input or usage (one line on stderr), 130
    interrupted (Ctrl-C); a closed output pipe (``eigenmotion info ... | head``) ends quietly."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error (already reported)
        return exc.code if isinstance(exc.code, int) else 2
    except KeyboardInterrupt:
        return _interrupted()
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return int(args.run(args) or 0)
    except KeyboardInterrupt:
        return _interrupted()
    except BrokenPipeError:
        return _broken_pipe()
    except (MotionFileError, ValueError, KeyError) as exc:
        return _error(str(exc) if not isinstance(exc, KeyError) else f"missing {exc}")
    except OSError as exc:  # e.g. a disk that filled up or a folder that went away while writing
        where = f"{exc.filename}: " if exc.filename else ""
        return _error(f"{where}{exc.strerror or exc}")


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning from the library as one line, without its source line."""
    progress_end()
    print(f"warning: {' '.join(str(message).split())}", file=sys.stderr)


def _interrupted() -> int:
    progress_end()
    print("eigenmotion: interrupted", file=sys.stderr)
    return 130


def _broken_pipe() -> int:
    # the reader went away: send the rest of our output to /dev/null, so that the interpreter's
    # final flush of stdout does not fail again with a traceback
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout without a file descriptor (captured)
        pass
    return 141  # 128 + SIGPIPE, as a shell reports a command killed by a closed pipe


def progress_end() -> None:
    """End a progress bar left open on the terminal (an interrupted command)."""
    from .progress import close_open_bar

    close_open_bar()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
