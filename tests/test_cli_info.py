from __future__ import annotations

import json

from eigenmotion.cli import main
from tests.conftest import bundled


def test_info_json(capsys):
    assert main(["info", "--json", str(bundled("07_01"))]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == 316
    assert out["fps"] == 120.0
    assert out["n_joints"] == 31
    assert out["dof"] == 62
    assert 1.4 < out["extent_m"]["size"][1] < 1.9  # a standing person, metres


def test_info_text_on_folder(capsys, tiny_dir):
    assert main(["info", str(tiny_dir)]) == 0
    out = capsys.readouterr().out
    assert "tiny.bvh" in out and "tiny.amc" in out
    assert "frames   2 at 25 fps" in out


def test_info_bad_file_exit_code(tmp_path, capsys):
    p = tmp_path / "bad.bvh"
    p.write_text("HIERARCHY\nROOT a\n{\nOFFSET 0 0 x\n")
    assert main(["info", str(p)]) == 2
    assert "bad.bvh:4: OFFSET: 'x' is not a number" in capsys.readouterr().err
