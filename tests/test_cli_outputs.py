"""Planned outputs (all or nothing), progress bars and the parse-time number checks of the CLI."""

from __future__ import annotations

import argparse
import os

import pytest

from eigenmotion.cli import checks
from eigenmotion.cli.checks import UsageError
from eigenmotion.cli.outputs import Outputs, describe


def _files(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_outputs_appear_together_at_commit(tmp_path):
    with Outputs() as out:
        a = out.file(tmp_path / "new" / "deep" / "a.txt", "-o")
        b = out.folder(tmp_path / "figs", "--figs")
        a.write_text("a")
        (b / "one.png").write_text("1")
        assert not (tmp_path / "new" / "deep" / "a.txt").exists() and not (tmp_path / "figs").exists()
        written = out.commit()
    assert written == [tmp_path / "new" / "deep" / "a.txt", tmp_path / "figs" / "one.png"]
    assert _files(tmp_path) == ["figs", "figs/one.png", "new", "new/deep", "new/deep/a.txt"]


def test_a_failed_command_leaves_nothing_and_keeps_the_previous_result(tmp_path):
    (tmp_path / "a.txt").write_text("previous")
    with pytest.raises(KeyboardInterrupt), Outputs() as out:
        out.file(tmp_path / "a.txt", "-o").write_text("new")
        out.file(tmp_path / "made" / "for" / "b.txt", "-o").write_text("new")
        raise KeyboardInterrupt
    assert _files(tmp_path) == ["a.txt"]  # the folders made for the outputs are gone too
    assert (tmp_path / "a.txt").read_text() == "previous"


def test_a_folder_output_into_an_existing_folder_keeps_its_other_files(tmp_path):
    (tmp_path / "figs").mkdir()
    (tmp_path / "figs" / "mine.txt").write_text("keep")
    (tmp_path / "figs" / "q.png").write_text("old")
    with Outputs() as out:
        f = out.folder(tmp_path / "figs", "-o")
        (f / "q.png").write_text("new")
        (f / "sub").mkdir()
        (f / "sub" / "x.png").write_text("x")
        written = out.commit()
    assert sorted(written) == [tmp_path / "figs" / "q.png", tmp_path / "figs" / "sub" / "x.png"]
    assert (tmp_path / "figs" / "mine.txt").read_text() == "keep"
    assert (tmp_path / "figs" / "q.png").read_text() == "new"
    assert not [p for p in tmp_path.rglob(".*")]  # no staging folder, no backup left


def test_a_rename_that_fails_half_way_restores_the_previous_results(tmp_path, monkeypatch):
    (tmp_path / "a.txt").write_text("previous a")
    (tmp_path / "b.txt").write_text("previous b")
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(dst)
        if len(calls) == 4:  # a's backup and a, b's backup, then b fails
            raise OSError(28, "No space left on device")
        real(src, dst)

    with Outputs() as out:
        out.file(tmp_path / "a.txt", "-o").write_text("new a")
        out.file(tmp_path / "b.txt", "-o").write_text("new b")
        monkeypatch.setattr(os, "replace", flaky)
        with pytest.raises(OSError, match="No space"):
            out.commit()
        monkeypatch.setattr(os, "replace", real)
    assert (tmp_path / "a.txt").read_text() == "previous a" and (tmp_path / "b.txt").read_text() == "previous b"
    assert _files(tmp_path) == ["a.txt", "b.txt"]


@pytest.mark.parametrize(
    ("make", "path", "folder", "message"),
    [
        (lambda d: (d / "x").mkdir(), "x", False, "is a folder; give a file name"),
        (lambda d: (d / "x").write_text(""), "x", True, "is a file; give a folder"),
        (lambda d: (d / "f").write_text(""), "f/x.npz", False, "f: is a file, not a folder"),
        (lambda d: (d / "f").write_text(""), "f/g/h/x.npz", False, "f: is a file, not a folder"),
        (lambda d: (d / "in.npz").write_text(""), "in.npz", False, "is also an input"),
    ],
)
def test_impossible_outputs_are_refused_when_planned(tmp_path, make, path, folder, message):
    make(tmp_path)
    before = _files(tmp_path)
    with pytest.raises(UsageError, match=message) as err, Outputs(inputs=[tmp_path / "in.npz"]) as out:
        (out.folder if folder else out.file)(tmp_path / path, "-o/--output")
    assert str(err.value).startswith("-o/--output: ")
    assert _files(tmp_path) == before


def test_describe_summarises_large_folders(tmp_path):
    files = [tmp_path / "f" / f"overlay_{i:05d}.png" for i in range(300)]
    assert describe(files) == [f"wrote 300 files in {tmp_path / 'f'}/ (overlay_00000.png ... overlay_00299.png)"]
    assert describe(files[:2]) == [f"wrote {files[0]}", f"wrote {files[1]}"]


def test_number_checks():
    assert checks.positive_int("3") == 3
    assert checks.fraction("0") == 0.0
    assert checks.variance_fraction("1") == 1.0
    for parse, bad in [
        (checks.positive_int, "0"),
        (checks.positive_int, "2.5"),
        (checks.fraction, "1"),
        (checks.variance_fraction, "0"),
        (checks.non_negative_float, "-0.1"),
        (checks.positive_float, "nan"),
        (checks.height_m, "175"),
        (checks.output_path, " "),
    ]:
        with pytest.raises(argparse.ArgumentTypeError):
            parse(bad)


def test_progress_bars_draw_only_when_asked(monkeypatch, capsys):
    from eigenmotion.cli import progress

    monkeypatch.setenv("EIGENMOTION_PROGRESS", "0")
    progress.bar("tracking")(5, 10)
    assert capsys.readouterr().err == ""
    monkeypatch.setenv("EIGENMOTION_PROGRESS", "1")
    report = progress.bar("tracking", min_interval=0)
    report(5, 10)
    assert capsys.readouterr().err == "\rtracking [###############...............] 5/10"
    progress.close_open_bar()  # an interrupted bar ends its line
    assert capsys.readouterr().err == "\n"
    report(10, 10)
    assert capsys.readouterr().err.endswith("10/10\n")


def test_a_folder_that_cannot_be_written_is_named(tmp_path, monkeypatch):
    import tempfile

    def refuse(**_):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(tempfile, "mkdtemp", refuse)  # as a read-only folder would (even for root)
    with pytest.raises(UsageError, match=r"-o: cannot write in folder .*: Permission denied"), Outputs() as out:
        out.file(tmp_path / "new" / "a.npz", "-o")
    assert _files(tmp_path) == []  # the folder made for it is removed again
