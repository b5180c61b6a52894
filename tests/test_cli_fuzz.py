"""A careless user at the command line: every command driven with bad files, bad numbers, bad
output paths, missing extras and interruptions (Ctrl-C simulated by a KeyboardInterrupt raised
mid-run, after some outputs were written).

Every case must end with exit code 2 (130 for Ctrl-C, 141 for a closed pipe), exactly one line
on stderr naming the file or option (nothing for a closed pipe), no traceback, no new file in
the output folder, and a previous result at the output path left as it was. The bad numbers are
drawn from pools with a seeded generator. The counts by outcome are printed at the end
(``pytest -s``)."""

from __future__ import annotations

import json
import os
import warnings
import zipfile
from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

from eigenmotion.cli import main
from eigenmotion.io import write_camera, write_cameras
from eigenmotion.pipelines import learn
from eigenmotion.rig import up_rotation
from tests.conftest import DATA, bundled

SEED = 20260101
OUTCOMES: Counter = Counter()


@dataclass
class Inputs:
    root: Path
    model: Path
    camera: Path
    keypoints: Path
    mocap: Path
    files: dict[str, Path]  # bad files by kind
    rig: Path  # two cameras (side, front) in a Z-up world, with their keypoints below
    rig_keypoints: tuple[Path, Path]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Inputs:
    """A tiny walk model (2 bundled trials, 9 samples per cycle), a camera and 12 frames of
    COCO keypoints that track, and a zoo of bad files."""
    from eigenmotion.evaluation.protocol import synthetic_sequence, virtual_camera
    from tests.test_cli import _write_coco

    root = tmp_path_factory.mktemp("fuzz_inputs")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model, _ = learn([bundled("07_01"), bundled("08_01")], "walk", n_samples=9)
    model_path = model.save(root / "walk.npz")
    seq = synthetic_sequence(bundled("07_01"), every=8)
    write_camera(root / "cam.json", seq.camera)
    _write_coco(root / "kp.json", seq.camera.project(seq.truth[:12]))
    rig_cams = z_up_rig(seq.camera, virtual_camera(seq.truth, "front"))
    write_cameras(root / "rig.toml", rig_cams)
    for cam in rig_cams:
        _write_coco(root / f"kp_{cam.name}.json", cam.project(seq.truth[:12] @ up_rotation("z")))
    mocap = bundled("07_01")
    rng = np.random.default_rng(SEED)
    bad: dict[str, Path] = {}

    def put(name: str, content: str | bytes) -> None:
        p = root / name
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
        bad[name] = p

    put("empty.npz", b"")
    put("text.npz", "this is not a model\n")
    put("random.npz", rng.bytes(300))
    put("truncated.npz", model_path.read_bytes()[:500])
    with zipfile.ZipFile(root / "nometa.npz", "w") as z:
        z.writestr("mean.npy", b"\x93NUMPY")
    bad["nometa.npz"] = root / "nometa.npz"
    put("motion_as_model.bvh", (DATA / "tiny.bvh").read_text())
    put("broken.bvh", "HIERARCHY\nROOT hips\n{\n  OFFSET 0 0 zero\n")
    put("empty.bvh", "")
    put("random.amc", rng.bytes(200))
    put("junk.txt", "hello\n")
    put("kp_empty.json", "[]")
    put("kp_notjson.json", "{ not json")
    put("kp_strings.json", json.dumps([{"image_id": 0, "keypoints": ["a"] * 51}]))
    put("kp_short.json", json.dumps([{"image_id": 0, "keypoints": [1, 2, 3]}]))
    put("kp_allnan.json", json.dumps([{"image_id": 0, "keypoints": [None] * 51}]))
    put("kp_body25.json", json.dumps([{"people": [{"pose_keypoints_2d": [100.0, 100.0, 0.9] * 25}]}]))
    put("kp_numbers.json", "[1, 2, 3]")
    put("cam_notjson.json", "{ camera")
    put("cam_empty.json", "{}")
    put("cam_text.yml", "this: is: not: opencv\n")
    put("keys_notjson.json", "[[1, 2")
    put("keys_list.json", "[1, 2, 3]")
    from eigenmotion.cameras import Camera

    start = seq.truth[0, 0]  # the root at frame 0, where the render cases start
    eye = start + [5.0, 0.0, 0.0]  # looking 60 degrees away from the person: in front, outside the image
    write_camera(root / "cam_away.json", Camera.look_at(eye, eye + [-2.5, 0.0, 4.33], 600))
    write_camera(root / "cam_behind.json", Camera.look_at(eye, eye + [5.0, 0.0, 0.0], 600))
    bad["cam_away.json"], bad["cam_behind.json"] = root / "cam_away.json", root / "cam_behind.json"
    (root / "emptydir").mkdir()
    bad["emptydir"] = root / "emptydir"
    # rigs and multi-camera keypoints that cannot be tracked
    write_cameras(root / "rig_one.toml", rig_cams[:1])
    bad["rig_one.toml"] = root / "rig_one.toml"
    write_cameras(root / "rig_twice.toml", [rig_cams[0], replace(rig_cams[1], name="side")])
    bad["rig_twice.toml"] = root / "rig_twice.toml"
    k = rig_cams[1].K.copy()
    k[0, 2] = 5 * rig_cams[1].width
    write_cameras(root / "rig_centre.toml", [rig_cams[0], replace(rig_cams[1], K=k)])
    bad["rig_centre.toml"] = root / "rig_centre.toml"
    put("rig_broken.qca.txt", "<?xml version='1.0'?><calibration><cameras><camera serial='a'>")
    put("rig_toml.toml", "[cam_0\nmatrix = 3\n")
    _write_coco(root / "kp_front5.json", rig_cams[1].project(seq.truth[:5] @ up_rotation("z")))
    bad["kp_front5.json"] = root / "kp_front5.json"
    kp_b25 = [{"people": [{"pose_keypoints_2d": [300.0, 200.0, 0.9] * 25}]} for _ in range(12)]
    put("kp_front_body25.json", json.dumps(kp_b25))
    _write_coco(root / "kp_far.json", rig_cams[1].project(seq.truth[:12] @ up_rotation("z")) * 40)
    bad["kp_far.json"] = root / "kp_far.json"
    rig_kp = (root / "kp_side.json", root / "kp_front.json")
    return Inputs(root, model_path, root / "cam.json", root / "kp.json", mocap, bad, root / "rig.toml", rig_kp)


def z_up_rig(*cameras):
    """The protocol's Y-up cameras as a rig in a Z-up world (the same images), named side, front, ..."""
    names = ["side", "front", "diagonal", "back"]
    r_track_world = up_rotation("z")
    return [replace(c, R_cam_world=c.R_cam_world @ r_track_world, name=n) for c, n in zip(cameras, names, strict=False)]


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()} | {
        str(p.relative_to(folder)) + "/": b"" for p in sorted(folder.rglob("*")) if p.is_dir()
    }


def run_case(argv: list[str], out: Path, capsys, expect: int = 2, names: tuple[str, ...] = ()) -> list[str]:
    """Run one command line; the problems found with its outcome (empty: it behaved)."""
    before = _tree(out)
    code = main(argv)
    captured = capsys.readouterr()
    err = captured.err
    # what the command said of its results before it failed (notes, warnings) is not the error
    lines = [line for line in err.splitlines() if not line.startswith(("note: ", "warning: "))]
    problems = []
    if code != expect:
        problems.append(f"exit code {code}, expected {expect}")
    if "Traceback" in err + captured.out:
        problems.append("traceback")
    if expect == 141:
        if err:
            problems.append(f"stderr not empty: {err!r}")
    elif len(lines) != 1:
        problems.append(f"{len(lines)} lines on stderr: {err!r}")
    elif names and not any(n in lines[0] for n in names):
        problems.append(f"stderr does not name {' or '.join(names)}: {lines[0]!r}")
    after = _tree(out)
    if after != before:
        new = sorted(set(after) - set(before))
        changed = sorted(k for k in before if after.get(k) != before[k])
        problems.append(f"output folder changed: new {new}, changed or removed {changed}")
    OUTCOMES[
        {2: "exit 2, one line", 130: "Ctrl-C: exit 130, one line", 141: "closed pipe: exit 141, silent"}.get(
            expect, str(expect)
        )
        if not problems
        else "FAILED"
    ] += 1
    return problems


def _fill(template: list[str], inp: Inputs, out: Path) -> list[str]:
    subs = {
        "{model}": str(inp.model),
        "{cam}": str(inp.camera),
        "{kp}": str(inp.keypoints),
        "{mocap}": str(inp.mocap),
        "{mocap2}": str(bundled("08_01")),
        "{rig}": str(inp.rig),
        "{kpa}": str(inp.rig_keypoints[0]),
        "{kpb}": str(inp.rig_keypoints[1]),
        "{out}": str(out),
    }
    filled = []
    for a in template:
        for k, v in subs.items():
            a = a.replace(k, v)
        filled.append(a)
    return filled


# every command with its smallest good call; {out} is the output folder
GOOD = {
    "info": ["info", "{mocap}"],
    "learn": ["learn", "--activity", "walk", "{mocap}", "{mocap2}", "-o", "{out}/walk.npz", "--samples", "9"],
    "sample": ["sample", "{model}", "-o", "{out}/s.bvh"],
    "report": ["report", "{model}", "-o", "{out}/fig"],
    "track": ["track", "{model}", "--keypoints", "{kp}", "--camera", "{cam}", "-o", "{out}/t", "--online"],
    "track_rig": [
        *("track", "{model}", "--rig", "{rig}", "--up", "z"),
        *("--keypoints", "{kpa}", "{kpb}", "-o", "{out}/t", "--online"),
    ],
    "evaluate": ["evaluate", "{model}", "{mocap}", "--json", "{out}/e.json", "--online", "--every", "8"],
    "recognise": ["recognise", "{model}", "{mocap}", "--json", "{out}/r.json"],
    "bench": ["bench", "{mocap}", "--model", "{model}", "--json", "{out}/b.json", "--every", "8"],
    "demo": ["demo", "-o", "{out}/demo", "--every", "16"],
    "render": ["render", "{mocap}", "-o", "{out}/r", "--frames", "0:16", "--every", "8"],
}

# option -> (commands that take it, pool of bad values)
POSITIVE_INT = ["0", "-2", "1.5", "x", "", "nan", "1e9999"]
BAD_NUMBERS = [
    ("--variance", ["learn"], ["0", "2", "-0.5", "nan", "inf", "x", "1.01"]),
    ("--components", ["learn"], ["0", "-1", "2.5", "x"]),
    ("--samples", ["learn"], ["0", "3", "-9", "x"]),
    ("--cycles", ["sample"], ["0", "-2", "x", "1.5"]),
    ("--fps", ["sample", "track", "track_rig"], ["0", "-30", "nan", "inf", "x"]),
    ("--scale", ["sample"], ["-1", "nan", "x"]),
    ("--seed", ["sample", "evaluate", "bench"], ["x", "1.5"]),
    ("--height", ["track", "track_rig"], ["-1", "0", "175", "nan", "x"]),
    ("--robust", ["track", "track_rig"], ["0", "-3", "nan"]),
    ("--window", ["track", "track_rig", "evaluate", "bench"], POSITIVE_INT),
    ("--weights", ["track", "evaluate"], ["0", "-1", "inf"]),
    ("--components", ["track", "evaluate"], ["-1", "x"]),
    ("--every", ["evaluate", "recognise", "bench", "demo"], POSITIVE_INT),
    ("--drop", ["evaluate", "bench"], ["1", "1.0", "-0.1", "2", "nan"]),
    ("--noise-px", ["evaluate", "bench"], ["-1", "nan", "inf", "x"]),
    ("--particles", ["bench"], ["0", "-5", "x"]),
    ("--layers", ["bench"], ["0", "x"]),
    ("--annealed-particles", ["bench"], ["0"]),
    ("--camera-height", ["track"], ["0", "-1", "nan", "x"]),
    ("--masks", ["track"], ["/nonexistent-masks", "."]),
    ("--background", ["track"], ["/nonexistent.png"]),
    ("--image-size", ["track"], ["640", "0x480", "axb", "-640x480"]),
    ("--up", ["track_rig"], ["up", "w", "+z", ""]),
    ("--focal-scale", ["evaluate"], ["0", "-1", "nan"]),
    ("--drop-runs", ["evaluate"], ["-1", "nan", "x"]),
    ("--cues", ["evaluate"], ["", ",", "joints,joints", "stereo", "joints;silhouette"]),
    ("--elevation", ["evaluate"], ["nan", "inf", "x"]),
    ("--every", ["render"], POSITIVE_INT),
    ("--girth", ["render"], ["0", "-1", "nan", "inf", "x"]),
    ("--noise", ["render"], ["-1", "nan", "inf", "x"]),
    ("--blur", ["render"], ["-0.5", "nan", "x"]),
    ("--seed", ["render"], ["-1", "x", "1.5"]),
    ("--fps", ["render"], ["0", "-30", "nan", "x"]),
    ("--frames", ["render"], ["5:2", "3:3", "-1:4", "a:b", "7", "", "1.5:3"]),
]


def test_bad_numbers_are_refused_at_parse_time(inputs, tmp_path, capsys):
    rng = np.random.default_rng(SEED)
    failures = []
    for flag, commands, pool in BAD_NUMBERS:
        for command in commands:
            values = rng.choice(pool, size=min(3, len(pool)), replace=False)
            for value in values:
                out = tmp_path / f"{command}{flag}{value}".replace("/", "_")
                out.mkdir()
                argv = [*_fill(GOOD[command], inputs, out), flag, str(value)]
                if problems := run_case(argv, out, capsys, names=(flag,)):
                    failures.append((argv, problems))
    assert not failures, "\n".join(f"{' '.join(a)}: {p}" for a, p in failures)


def _bad_file_cases(inp: Inputs) -> list[tuple[str, list[str], str]]:
    """(command, argv template, the bad file's name that the message must name)."""
    f = inp.files
    models = ["empty.npz", "text.npz", "random.npz", "truncated.npz", "nometa.npz", "motion_as_model.bvh", "emptydir"]
    mocaps = ["broken.bvh", "empty.bvh", "random.amc", "junk.txt", "emptydir"]
    cases = []
    for name in models:
        for command in ("sample", "report", "track", "evaluate", "recognise"):
            cases.append((command, [str(f[name]) if a == "{model}" else a for a in GOOD[command]], name))
        cases.append(("bench", [str(f[name]) if a == "{model}" else a for a in GOOD["bench"]], name))
    cases.append(
        ("sample", [str(inp.root / "missing.npz") if a == "{model}" else a for a in GOOD["sample"]], "missing.npz")
    )
    for name in mocaps:
        for command in ("info", "learn", "evaluate", "recognise", "bench"):
            template = [a for a in GOOD[command] if a != "{mocap2}"]
            cases.append((command, [str(f[name]) if a == "{mocap}" else a for a in template], name))
    cases.append(("info", ["info", str(inp.root / "nowhere.bvh")], "nowhere.bvh"))
    for name in mocaps:
        cases.append(("render", [str(f[name]) if a == "{mocap}" else a for a in GOOD["render"]], name))
    cases.append(
        ("render", [str(inp.root / "nowhere.amc") if a == "{mocap}" else a for a in GOOD["render"]], "nowhere")
    )
    for name in ["cam_notjson.json", "cam_empty.json", "cam_text.yml", "junk.txt", "emptydir", "random.npz"]:
        cases.append(("render", [*GOOD["render"], "--camera", str(f[name])], name))
    cases.append(("render", [*GOOD["render"], "--camera", str(inp.root / "nocam.json")], "nocam.json"))
    cases.append(("render", [*GOOD["render"], "--camera", str(f["cam_away.json"])], "cam_away.json"))  # sees nobody
    cases.append(("render", [*GOOD["render"], "--camera", str(f["cam_behind.json"])], "cam_behind.json"))
    cases.append(("render", [*GOOD["render"], "--frames", "0:100000"], "--frames"))  # beyond the file
    rest = ["render", str(bundled("07_04")), "-o", "{out}/r", "--frames", "0:3"]  # the BVH's leading rest pose
    cases.append(("render", rest, "--frames"))
    cases.append(("render", [*GOOD["render"], "--fps", "25"], "--fps"))  # a video's rate without --video
    kps = [
        "kp_empty.json",
        "kp_notjson.json",
        "kp_strings.json",
        "kp_short.json",
        "kp_allnan.json",
        "kp_numbers.json",
        "junk.txt",
        "emptydir",
        "random.npz",
    ]
    for name in kps:
        cases.append(("track", [str(f[name]) if a == "{kp}" else a for a in GOOD["track"]], name))
    # COCO keypoints read as OpenPose, and OpenPose as COCO: the message says what the file is
    cases.append(("track", [*GOOD["track"], "--layout", "body25"], "coco17"))
    cases.append(
        (
            "track",
            [str(f["kp_body25.json"]) if a == "{kp}" else a for a in GOOD["track"]] + ["--layout", "coco17"],
            "body25",
        )
    )
    for name in ["cam_notjson.json", "cam_empty.json", "cam_text.yml", "junk.txt", "emptydir", "random.npz"]:
        cases.append(("track", [str(f[name]) if a == "{cam}" else a for a in GOOD["track"]], name))
    for name in ["keys_notjson.json", "keys_list.json", "junk.txt"]:
        cases.append(("learn", [*GOOD["learn"], "--keys", str(f[name])], name))
    cases.append(("track", [*GOOD["track"], "--frames", str(f["emptydir"])], "emptydir"))
    cases.append(("track", [*GOOD["track"], "--frames", str(inp.root / "noframes")], "noframes"))
    cases.append(("track", [*GOOD["track"], "--video", str(f["junk.txt"])], "junk.txt"))
    cases.append(("track", [*GOOD["track"], "--video", str(inp.root / "none.mp4")], "none.mp4"))
    cases.append(("track", [*GOOD["track"], "--video", str(f["junk.txt"]), "--frames", str(f["emptydir"])], "--frames"))
    cases += _bad_rig_cases(inp)
    cases.append(("demo", [*GOOD["demo"], "--trial", "35_02"], "--trial"))  # not bundled
    cases.append(("demo", [*GOOD["demo"], "--trial", "64_02"], "--trial"))  # a golf swing
    cases.append(("demo", [*GOOD["demo"], "--trial", "07_01"], "--trial"))  # a training walk
    cases.append(("learn", ["learn", "--activity", "walk+run", f"wlak={inp.mocap}", "-o", "{out}/m.npz"], "wlak"))
    two = [str(bundled("07_01")), str(bundled("08_01"))]
    cases.append(
        (
            "learn",
            ["learn", "--activity", "walk", *two, "-o", "{out}/m.npz", "--samples", "9", "--components", "50"],
            "--components",
        )
    )
    return cases


def _bad_rig_cases(inp: Inputs) -> list[tuple[str, list[str], str]]:
    """``track --rig``: bad rigs, keypoints that do not fit the rig, and options that do not fit together."""
    f = inp.files
    good = GOOD["track_rig"]

    def with_rig(name: str) -> list[str]:
        return [str(f[name]) if a == "{rig}" else a for a in good]

    def with_kp(b: str) -> list[str]:
        return [str(b) if a == "{kpb}" else a for a in good]

    cases = [("track", with_rig(n), n) for n in ("rig_one.toml", "rig_twice.toml", "rig_centre.toml")]
    cases += [("track", with_rig(n), n) for n in ("rig_broken.qca.txt", "rig_toml.toml", "junk.txt", "emptydir")]
    cases.append(("track", [str(inp.root / "norig.qca.txt") if a == "{rig}" else a for a in good], "norig.qca.txt"))
    cases += [("track", with_kp(f[n]), n) for n in ("kp_front5.json", "kp_front_body25.json", "kp_far.json")]
    cases += [("track", with_kp(f[n]), n) for n in ("kp_notjson.json", "kp_empty.json", "emptydir")]
    cases.append(("track", with_kp(str(inp.root / "nokp.json")), "nokp.json"))
    one = [a for a in good if a != "{kpb}"]
    cases.append(("track", one, "--keypoints"))  # one source for two cameras
    cases.append(("track", [*good[:-3], "{kpa}", "-o", "{out}/t", "--online"], "--keypoints"))  # three sources
    i = good.index("{kpa}")
    named = [*good[:i], "side={kpa}", "top={kpb}", *good[i + 2 :]]
    cases.append(("track", named, "top"))  # no camera of that name
    cases.append(("track", [*good[:i], "side={kpa}", "side={kpb}", *good[i + 2 :]], "side"))  # one camera twice
    cases.append(("track", [*good[:i], "side={kpa}", *good[i + 2 :]], "--keypoints"))  # one camera is not a rig
    cases.append(("track", [*good[:i], "side={kpa}", "{kpb}", *good[i + 2 :]], "NAME=PATH"))  # mixed
    for option in (["--camera", "{cam}"], ["--image-size", "640x480"], ["--estimate-camera"], ["--frames", "{out}"]):
        cases.append(("track", [*good, *option], option[0]))
    cases.append(("track", [a for a in good if a not in ("--keypoints", "{kpa}", "{kpb}")], "--keypoints"))
    cases.append(("track", [*GOOD["track"], "--up", "z"], "--up"))  # a rig's option without a rig
    cases.append(("track", [*GOOD["track"][:4], "{kpa}", *GOOD["track"][4:]], "--rig"))  # two sources, no rig
    cases.append(("track", [*good, "--up", "x"], "--up"))  # the wrong up axis: the person lies down
    return cases


def test_bad_files_get_one_line_naming_them(inputs, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("eigenmotion.cli.commands.learn", _fast_learn(inputs))
    failures = []
    for i, (command, template, name) in enumerate(_bad_file_cases(inputs)):
        out = tmp_path / f"{i:03d}_{command}"
        out.mkdir()
        argv = _fill(template, inputs, out)
        if problems := run_case(argv, out, capsys, names=(name,)):
            failures.append((argv, problems))
    assert not failures, "\n".join(f"{' '.join(a)}: {p}" for a, p in failures)


def _fast_learn(inp: Inputs, always: bool = False):
    """``learn`` as the commands call it, but the bundled-data default (bench, demo) replaced by
    the tiny model (``always``: every call), and explicit files learned as given."""
    from eigenmotion.models import LearnReport, MotionModel
    from eigenmotion.pipelines import learn as real_learn

    def fake(sources, activity, **kw):
        if always or len(sources) > 5:  # the bundled trials: use the tiny model instead
            return MotionModel.load(inp.model), LearnReport()
        return real_learn(sources, activity, **kw)

    return fake


def _bad_output_cases(inp: Inputs, out: Path) -> list[tuple[list[str], str]]:
    """(argv, what the message must name): outputs that cannot be written, checked before the work."""
    (out / "adir").mkdir()
    (out / "afile").write_text("previous result\n")
    cases = []
    file_outputs = {
        "learn": "-o",
        "sample": "-o",
        "evaluate": "--json",
        "recognise": "--json",
        "bench": "--json",
    }
    for command, flag in file_outputs.items():
        base = _fill(GOOD[command], inp, out)
        i = base.index(flag)
        for bad in (str(out / "adir"), str(out / "afile" / "x.out"), str(out / "afile" / "deeper" / "x.out"), ""):
            cases.append(([*base[: i + 1], bad, *base[i + 2 :]], flag))
    for command in ("report", "demo", "render"):
        base = _fill(GOOD[command], inp, out)
        i = base.index("-o")
        for bad in (str(out / "afile"), str(out / "afile" / "sub")):
            cases.append(([*base[: i + 1], bad, *base[i + 2 :]], "-o"))
    base = _fill(GOOD["evaluate"], inp, out)
    cases.append(([*base, "--output", str(out / "afile")], "--output"))
    base = _fill(GOOD["render"], inp, out)
    for bad in (str(out / "adir"), str(out / "afile" / "v.mp4"), ""):
        cases.append(([*base, "--video", bad], "--video"))
    cases.append((["render", str(inp.mocap), "-o", str(inp.mocap)], "-o"))  # the input as the output folder
    track = _fill(GOOD["track"], inp, out)
    i = track.index("-o")
    for bad in (str(out / "afile" / "t"), str(out / "adir" / "")):
        cases.append(([*track[: i + 1], bad, *track[i + 2 :]], "-o"))
    (out / "t.json").mkdir()  # one of track's outputs is in the way
    cases.append((track, "t.json"))
    cases.append((_fill(GOOD["track_rig"], inp, out), "t.json"))
    (out / "r_overlay_front.png").mkdir()
    rig = _fill(GOOD["track_rig"], inp, out)
    cases.append(([*rig[: rig.index("-o") + 1], str(out / "r"), *rig[rig.index("-o") + 2 :], "--overlay"], "front"))
    cases.append(([*track, "--frames", str(inp.root), "--overlay"], "frames"))  # no images in that folder
    # an output that is one of the command's inputs
    cases.append((["sample", str(inp.model), "-o", str(inp.model)], "-o"))
    return cases


def test_bad_output_paths_are_refused_before_the_work(inputs, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    failures = []
    for argv, name in _bad_output_cases(inputs, out):
        if problems := run_case(argv, out, capsys, names=(name,)):
            failures.append((argv, problems))
    assert not failures, "\n".join(f"{' '.join(a)}: {p}" for a, p in failures)


def test_missing_extras_are_named_before_the_work(inputs, tmp_path, capsys, monkeypatch):
    from eigenmotion.cli import checks

    real = checks.installed
    failures = []
    for missing, command, extra in [
        ("matplotlib", ["report"], "eigenmotion[viz]"),
        ("matplotlib", ["demo"], "eigenmotion[viz]"),
        ("matplotlib", ["track", "--overlay"], "eigenmotion[viz]"),
        ("av", ["track", "--video", str(inputs.files["junk.txt"])], "eigenmotion[video]"),
        ("PIL", ["render"], "eigenmotion[viz]"),
        ("av", ["render", "--video", "{out}/v.mp4"], "eigenmotion[video]"),
    ]:
        monkeypatch.setattr(checks, "installed", lambda m, missing=missing: m != missing and real(m))
        out = tmp_path / f"{missing}_{command[0]}{len(command)}"
        out.mkdir()
        argv = _fill([*GOOD[command[0]], *command[1:]], inputs, out)
        if problems := run_case(argv, out, capsys, names=(f"pip install '{extra}'",)):
            failures.append((argv, problems))
    assert not failures, "\n".join(f"{' '.join(a)}: {p}" for a, p in failures)


def _interrupt(*_a, **_k):
    raise KeyboardInterrupt


def _after(real, *, calls: int = 1):
    """``real``, but a KeyboardInterrupt after its ``calls``-th call returned (its output written)."""
    count = [0]

    def wrapped(*a, **k):
        value = real(*a, **k)
        count[0] += 1
        if count[0] >= calls:
            raise KeyboardInterrupt
        return value

    return wrapped


def _interruptions(inp: Inputs):
    """(command, argv template, the function to patch, its replacement factory, previous result paths)."""
    import eigenmotion.cli.commands as c
    import eigenmotion.tracking.pipeline as pipeline
    import eigenmotion.viz.report as viz
    from eigenmotion.models import MotionModel
    from eigenmotion.tracking import Tracker

    track_all = [*GOOD["track"], "--overlay"]
    return [
        ("info", GOOD["info"], (c, "motion_summary"), lambda real: _interrupt, []),
        ("learn", GOOD["learn"], (c, "learn"), lambda real: _interrupt, ["walk.npz"]),
        ("learn", GOOD["learn"], (MotionModel, "save"), _after, ["walk.npz"]),
        ("sample", GOOD["sample"], (c, "write_bvh"), _after, ["s.bvh"]),
        ("report", GOOD["report"], (viz, "skeleton_strip"), _after, ["fig/q_curve.png"]),
        ("track", GOOD["track"], (Tracker, "track"), lambda real: _interrupt, ["t.bvh"]),
        ("track", [*track_all[:-2], "--overlay"], (pipeline, "refine"), lambda real: _interrupt, ["t.bvh", "t.json"]),
        ("track", track_all, (viz, "overlay_strip"), lambda real: _interrupt, ["t.bvh", "t.npz", "t.json"]),
        ("track", track_all, (c.np, "savez"), _after, ["t.npz"]),
        ("track", GOOD["track_rig"], (Tracker, "track"), lambda real: _interrupt, ["t.bvh"]),
        ("track", [*GOOD["track_rig"], "--overlay"], (viz, "overlay_strip"), _after, ["t.bvh", "t_overlay_side.png"]),
        (
            "evaluate",
            [*GOOD["evaluate"], "--output", "{out}/npz"],
            (c, "aggregate"),
            lambda real: _interrupt,
            ["e.json", "npz/07_01.npz"],
        ),
        ("recognise", GOOD["recognise"], (c.StyleClassifier, "predict"), lambda real: _interrupt, ["r.json"]),
        (
            "bench",
            GOOD["bench"],
            ("eigenmotion.evaluation.bench", "track_particles"),
            lambda real: _interrupt,
            ["b.json"],
        ),
        ("demo", GOOD["demo"], (c, "evaluate_sequence"), lambda real: _interrupt, ["demo/walk_model.npz"]),
        ("demo", GOOD["demo"], (c, "write_bvh"), _after, ["demo/walk_model.npz", "demo/35_01_tracked.bvh"]),
        ("render", GOOD["render"], ("eigenmotion.render.scene", "retarget"), lambda real: _interrupt, ["r/truth.npz"]),
        (
            "render",
            [*GOOD["render"], "--video", "{out}/r.mp4"],
            ("eigenmotion.io.images", "write_png"),
            lambda real: _after(real, calls=3),
            ["r/frames/000000.png", "r.mp4"],
        ),
        ("render", GOOD["render"], (c.np, "savez_compressed"), _after, ["r/truth.npz", "r/camera.json"]),
    ]


def test_ctrl_c_leaves_nothing_and_keeps_the_previous_result(inputs, tmp_path, capsys, monkeypatch):
    import importlib

    monkeypatch.setattr("eigenmotion.cli.commands.learn", _fast_learn(inputs, always=True))
    failures = []
    for i, (command, template, (owner, attr), make, previous) in enumerate(_interruptions(inputs)):
        out = tmp_path / f"{i:02d}_{command}"
        out.mkdir()
        for rel in previous:  # a previous run's results, which must survive
            (out / rel).parent.mkdir(parents=True, exist_ok=True)
            (out / rel).write_text(f"previous {rel}\n")
        target = importlib.import_module(owner) if isinstance(owner, str) else owner
        with monkeypatch.context() as m:
            m.setattr(target, attr, make(getattr(target, attr)))
            argv = _fill(template, inputs, out)
            if problems := run_case(argv, out, capsys, expect=130, names=("interrupted",)):
                failures.append((argv, problems))
    assert not failures, "\n".join(f"{' '.join(a)}: {p}" for a, p in failures)


def test_a_closed_pipe_ends_quietly(inputs, tmp_path, capsys, monkeypatch):
    import sys

    class Closed:
        def write(self, _text):
            raise BrokenPipeError(32, "Broken pipe")

        def flush(self):
            raise BrokenPipeError(32, "Broken pipe")

        def fileno(self):
            raise ValueError("no descriptor")

    out = tmp_path / "pipe"
    out.mkdir()
    for argv in (["info", str(inputs.mocap)], ["info", "--json", str(inputs.mocap)]):
        with monkeypatch.context() as m:
            m.setattr(sys, "stdout", Closed())
            problems = run_case(argv, out, capsys, expect=141)
        assert not problems, problems


def test_good_calls_write_exactly_the_paths_given(inputs, tmp_path, capsys, monkeypatch):
    """Missing folders are created; names are kept as given; every file written is reported."""
    monkeypatch.setattr("eigenmotion.cli.commands.learn", _fast_learn(inputs, always=True))
    out = tmp_path / "good"
    model = out / "new" / "deeper" / "walk.model"
    assert (
        main(
            [
                "learn",
                "--activity",
                "walk",
                str(bundled("07_01")),
                str(bundled("08_01")),
                "--samples",
                "9",
                "-o",
                str(model),
            ]
        )
        == 0
    )
    assert model.is_file() and not model.with_name("walk.model.npz").exists()
    assert main(["sample", str(model), "-o", str(out / "s" / "walk.take2.bvh"), "--cycles", "1"]) == 0
    assert (out / "s" / "walk.take2.bvh").is_file()
    assert (
        main(
            [
                "track",
                str(model),
                "--keypoints",
                str(inputs.keypoints),
                "--camera",
                str(inputs.camera),
                "-o",
                str(out / "dots" / "subject35.take2"),
                "--online",
                "--overlay",
            ]
        )
        == 0
    )
    reported = capsys.readouterr().out
    for suffix in (".bvh", ".npz", ".json", "_overlay.png"):
        assert (out / "dots" / f"subject35.take2{suffix}").is_file()
        assert f"wrote {out / 'dots' / f'subject35.take2{suffix}'}" in reported
    leftovers = [p for p in out.rglob("*") if ".partial" in p.name or ".previous" in p.name]
    assert not leftovers
    OUTCOMES["good call, exit 0"] += 3


def test_a_rig_track_writes_the_rigs_world(inputs, tmp_path, capsys):
    """Two cameras of a Z-up rig: the joints come back in that world, one overlay per camera,
    and NAME=PATH in any order is the rig's order."""
    from eigenmotion.evaluation.protocol import synthetic_sequence

    out = tmp_path / "rig" / "walk"
    argv = [*_fill(GOOD["track_rig"], inputs, tmp_path), "--overlay"]
    argv[argv.index("-o") + 1] = str(out)
    assert main(argv) == 0
    reported = capsys.readouterr().out
    for suffix in (".bvh", ".npz", ".json", "_overlay_side.png", "_overlay_front.png"):
        assert f"wrote {out}{suffix}" in reported
    summary = json.loads(out.with_suffix(".json").read_text())
    assert summary["rig"]["up"] == "z" and [c["name"] for c in summary["cameras"]] == ["side", "front"]
    truth = synthetic_sequence(bundled("07_01"), every=8).truth[:12] @ up_rotation("z")  # the rig's world
    joints = np.array(summary["joints3d"])
    assert np.linalg.norm(joints - truth, axis=-1).mean() < 0.08  # the tiny model, online
    assert np.median(joints[..., 2]) > 0.5  # z is up
    world = np.array(summary["rig"]["world_from_tracking"])
    np.testing.assert_allclose(np.load(out.with_suffix(".npz"))["joints3d"], joints, atol=1e-5)
    g = np.array(summary["g"])  # the root in the tracker's world, y up
    np.testing.assert_allclose(g[:, :3] @ world[:3, :3].T + world[:3, 3], joints[:, 0], atol=1e-4)
    assert max(summary["reprojection_px"].values()) < 10.0
    i = argv.index("--keypoints")
    named = [*argv[: i + 1], f"front={argv[i + 2]}", f"side={argv[i + 1]}", *argv[i + 3 :]]
    named[named.index("-o") + 1] = str(out) + "2"
    assert main(named) == 0
    again = json.loads(Path(str(out) + "2.json").read_text())
    np.testing.assert_allclose(again["joints3d"], summary["joints3d"], atol=1e-9)
    OUTCOMES["good call, exit 0"] += 2


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("eigenmotion ")


def test_zz_counts(capsys):
    """The counts by outcome (printed; the cases above assert each one)."""
    with capsys.disabled():
        total = sum(OUTCOMES.values())
        print(f"\nCLI fuzz: {total} cases: " + ", ".join(f"{n} {k}" for k, n in sorted(OUTCOMES.items())))
    assert OUTCOMES["FAILED"] == 0
    if os.environ.get("PYTEST_XDIST_WORKER") is None and total:
        assert total >= 150
