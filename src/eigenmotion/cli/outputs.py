"""The files and folders one command writes: checked before the work, written all or nothing.

One behaviour for every command:

- an output path is checked when it is planned, before any work: a file output must not be an
  existing folder (and a folder output not an existing file), must not be one of the command's
  inputs, and its folder must be writable; **missing parent folders are created** (and removed
  again if the command fails);
- every output is first written under a hidden staging folder beside it
  (``.eigenmotion-XXXX.partial``), with its final name, and all outputs are renamed into place
  together when the command has succeeded. A command that fails or is interrupted leaves no
  output behind and never touches a previous result; a rename that fails half-way puts the
  previous results back;
- a folder output that already exists is not replaced as a whole: the new files are moved into
  it (replacing files of the same name), and other files in it stay.

Usage::

    with Outputs(inputs=[args.model]) as out:
        bvh = out.file(args.output, "-o/--output")   # staged path to write to
        ...                                          # the work; write to ``bvh``
        written = out.commit()                       # final paths of every file written
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from .checks import UsageError


@dataclass(frozen=True)
class _Target:
    final: Path
    staged: Path
    folder: bool
    option: str


class Outputs:
    """The planned outputs of one command (see the module notes)."""

    def __init__(self, inputs: Iterable = ()) -> None:
        self._inputs = {_key(Path(p)) for p in inputs if p is not None}
        self._staging: dict[str, Path] = {}  # final's folder -> its staging folder
        self._targets: list[_Target] = []
        self._created: list[Path] = []  # folders made for outputs, outermost first
        self._closed = False

    # ------------------------------------------------------------------ planning
    def file(self, path: str | Path, option: str) -> Path:
        """Plan the output file ``path`` (named by ``option`` in errors); returns where to write it."""
        return self._plan(Path(path), option, folder=False)

    def folder(self, path: str | Path, option: str) -> Path:
        """Plan the output folder ``path``; returns the (empty) folder to write its files into."""
        return self._plan(Path(path), option, folder=True)

    def _plan(self, p: Path, option: str, folder: bool) -> Path:
        if self._closed:
            raise RuntimeError("outputs already committed or discarded")
        if not p.name or p.name in (".", ".."):
            if not folder:
                raise UsageError(f"{option}: {p}: is a folder; give a file name")
            p = p.resolve()
        if _key(p) in self._inputs:
            raise UsageError(f"{option}: {p}: is also an input of this command; give another output name")
        if any(_key(t.final) == _key(p) for t in self._targets):
            raise UsageError(f"{option}: {p}: given for two outputs")
        if p.exists() or p.is_symlink():
            if folder and not p.is_dir():
                raise UsageError(f"{option}: {p}: is a file; give a folder")
            if not folder and p.is_dir():
                raise UsageError(f"{option}: {p}: is a folder; give a file name")
            if not folder and not os.access(p, os.W_OK):
                raise UsageError(f"{option}: {p}: exists and is not writable")
        parent = self._make_parents(p.parent, option)
        staging = self._staging.get(_key(parent))
        if staging is None:
            try:
                staging = Path(tempfile.mkdtemp(prefix=".eigenmotion-", suffix=".partial", dir=parent))
            except OSError as exc:
                raise UsageError(f"{option}: cannot write in folder {parent}: {exc.strerror or exc}") from None
            self._staging[_key(parent)] = staging
        staged = staging / p.name
        if folder:
            staged.mkdir()
        self._targets.append(_Target(p, staged, folder, option))
        return staged

    def _make_parents(self, parent: Path, option: str) -> Path:
        parent = parent if str(parent) else Path(".")
        missing = []
        d = parent
        while not d.exists():
            if d.is_symlink():
                raise UsageError(f"{option}: {d}: is a broken link")
            missing.append(d)
            if d.parent == d:
                break
            d = d.parent
        if d.exists() and not d.is_dir():
            raise UsageError(f"{option}: {d}: is a file, not a folder")
        for folder in reversed(missing):
            try:
                folder.mkdir()
            except OSError as exc:
                raise UsageError(f"{option}: cannot create folder {folder}: {exc.strerror or exc}") from None
            self._created.append(folder)
        return parent

    # ------------------------------------------------------------------ the end
    def commit(self) -> list[Path]:
        """Move every staged output into place; returns the final paths of the files written
        (a folder's files listed one by one). Outputs that were planned but not written are skipped."""
        if self._closed:
            raise RuntimeError("outputs already committed or discarded")
        moves: list[tuple[Path, Path]] = []
        for t in self._targets:
            if not t.staged.exists():
                continue
            if t.folder and t.final.is_dir():
                moves.extend(
                    (f, t.final / f.relative_to(t.staged)) for f in sorted(t.staged.rglob("*")) if not f.is_dir()
                )
            else:
                moves.append((t.staged, t.final))
        backups: list[tuple[Path, Path]] = []
        done: list[tuple[Path, Path]] = []
        made: list[Path] = []
        try:
            for i, (src, dst) in enumerate(moves):
                for d in reversed([*dst.parents]):
                    if not d.exists():
                        d.mkdir()
                        made.append(d)
                if dst.exists() and not dst.is_dir():
                    backup = dst.with_name(f".{dst.name}.previous-{os.getpid()}-{i}")
                    os.replace(dst, backup)
                    backups.append((backup, dst))
                os.replace(src, dst)
                done.append((src, dst))
        except BaseException:
            for src, dst in reversed(done):
                os.replace(dst, src)
            for backup, dst in reversed(backups):
                os.replace(backup, dst)
            for d in reversed(made):
                _rmdir_if_empty(d)
            self.discard()
            raise
        self._closed = True
        self._remove_staging()
        for backup, _ in backups:
            backup.unlink(missing_ok=True)
        written: list[Path] = []
        for _, dst in done:
            written.extend(sorted(f for f in dst.rglob("*") if f.is_file()) if dst.is_dir() else [dst])
        return written

    def discard(self) -> None:
        """Remove every staged output and the folders made for them (when empty)."""
        self._closed = True
        self._remove_staging()
        for d in reversed(self._created):
            _rmdir_if_empty(d)
        self._created = []

    def _remove_staging(self) -> None:
        for staging in self._staging.values():
            shutil.rmtree(staging, ignore_errors=True)
        self._staging = {}

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, *exc) -> None:
        if not self._closed:
            self.discard()


def _key(p: Path) -> str:
    return os.path.normcase(os.path.abspath(p))


def _rmdir_if_empty(d: Path) -> None:
    try:
        d.rmdir()
    except OSError:
        pass


def describe(written: list[Path], limit: int = 6) -> list[str]:
    """``wrote ...`` lines: one per file, or per folder when a folder received more than ``limit`` files."""
    by_folder: dict[Path, list[Path]] = {}
    for f in written:
        by_folder.setdefault(f.parent, []).append(f)
    lines = []
    for folder, files in by_folder.items():
        if len(files) > limit:
            lines.append(f"wrote {len(files)} files in {folder}/ ({files[0].name} ... {files[-1].name})")
        else:
            lines.extend(f"wrote {f}" for f in files)
    return lines
