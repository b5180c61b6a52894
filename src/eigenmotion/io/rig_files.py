"""Camera rigs: Qualisys ``.qca.txt``, EasyMocap ``intri.yml`` / ``extri.yml``, aniposelib / Pose2Sim
TOML and eigenmotion JSON, read into a :class:`~eigenmotion.rig.Rig`.

**Qualisys** (``<calibration><cameras><camera serial=...>`` XML, as QTM exports it and
Pose2Sim reads it). Per camera:

- ``intrinsic``: ``focalLengthU/V`` and ``centerPointU/V`` are in sensor sub-pixels, 64 to a
  pixel, over the whole sensor; the video is the sensor's ``fov_video`` window, so
  ``fx = focalLengthU / 64``, ``cx = centerPointU / 64 - left`` (``cy`` with ``top``), and the
  image is ``right - left + 1`` by ``bottom - top + 1`` pixels. A ``video_resolution`` such as
  ``720p`` scales all of it by 720 / 1080 (the window is given at 1080p).
  ``radialDistortion1..3`` and ``tangentalDistortion1..2`` are divided by 64 as well and read
  as OpenCV's ``k1, k2, k3, p1, p2`` — the conversion Pose2Sim makes (on the bundled capture
  the two readings, with and without the division, reproject within 0.2 px of each other:
  the data cannot tell them apart).
- ``transform``: the camera's position ``x, y, z`` in the world, millimetres, and a matrix
  ``r11 .. r33`` whose rows (row i = ``ri1 ri2 ri3``) are the camera's axes in the world, in
  Qualisys's camera frame: x right, y up in the image, looking along -z. OpenCV's frame (x
  right, y down, looking along +z) is that frame turned half a turn about x, so
  ``R_cam_world = diag(1, -1, -1) @ [r_ij]`` and ``t_cam_world = -R_cam_world @ position / 1000``.

These agree with Pose2Sim's own conversion of the same file to TOML to 1e-8 (the test suite
compares K, distortion, R and t camera by camera). Qualisys's world is Z up, metres.

**EasyMocap**: ``intri.yml`` (``names``, ``K_<name>``, ``dist_<name>`` 1 x 5) and ``extri.yml``
(``R_<name>`` a Rodrigues vector or ``Rot_<name>`` a 3 x 3 matrix, ``T_<name>`` metres;
``x_cam = R x_world + T``), in OpenCV FileStorage YAML. The files hold no image size: it is
taken from ``W_<name>`` / ``H_<name>`` when present, else as twice the principal point (a note
says so).

**TOML** (aniposelib, Pose2Sim) and **JSON** are read by :func:`read_cameras`.

The world's up axis (``up``) is Qualisys's Z unless given; for the other formats, unless
given, it is the world axis nearest to the cameras' mean image-up direction (cameras mounted
upright), and a note says which.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..cameras import Camera
from ..errors import MotionFileError
from ..rig import UP_AXES, Rig, image_up_axis
from .camera_files import _camera, _matrix, _parse_opencv_yaml, read_cameras

QUALISYS_SUBPIXELS = 64.0  # sensor sub-pixels per pixel in a .qca file
QUALISYS_TO_OPENCV = np.diag([1.0, -1.0, -1.0])  # half a turn about the camera's x axis
MAX_ASPECT = 2.0  # fx / fy beyond this (or below its inverse) is a mistake, not a lens


def read_rig(path: str | Path, up: str | None = None) -> Rig:
    """The cameras of a calibration file (or an EasyMocap folder holding ``intri.yml`` and
    ``extri.yml``) as a :class:`Rig`, with the transform into the tracker's Y-up world built
    from the world's ``up`` axis (one of :data:`eigenmotion.rig.UP_AXES`; see the module notes
    for the default).

    Raises
    ------
    MotionFileError
        Naming the file (and the camera) for a file that cannot be read, a rig of fewer than
        two cameras, two cameras of one name, or impossible intrinsics.
    """
    p = Path(path)
    if up is not None and up not in UP_AXES:
        raise MotionFileError(f"unknown up axis {up!r}; one of {', '.join(UP_AXES)}", p)
    notes: list[str] = []
    kind = _rig_kind(p)
    if kind == "easymocap":
        intri, extri = _easymocap_pair(p)
        cameras = read_easymocap(intri, extri, notes)
        where: Path = intri.parent
    elif kind == "qualisys":
        cameras, where = read_qualisys(p), p
    else:
        cameras, where = read_cameras(p), p
    for cam in cameras:
        _check_intrinsics(cam, where)
    if up is None:
        if kind == "qualisys":
            up = "z"
        else:
            up = image_up_axis(cameras)
            if up is None:
                raise MotionFileError(
                    "cannot tell the world's up axis from the cameras (their image-up directions "
                    f"disagree); give it (one of {', '.join(UP_AXES)})",
                    where,
                )
            notes.append(f"the rig's world is taken as {up} up (the cameras' mean image-up direction)")
    try:
        return Rig.from_cameras(cameras, up, source=str(where), notes=notes)
    except ValueError as exc:
        raise MotionFileError(str(exc), where) from exc


def _rig_kind(p: Path) -> str:
    name = p.name.lower()
    if p.is_dir() or name in ("intri.yml", "extri.yml", "intri.yaml", "extri.yaml"):
        return "easymocap"
    if not p.is_file():
        raise MotionFileError("camera rig file not found", p)
    if name.endswith((".qca.txt", ".qca", ".xml")):
        return "qualisys"
    if name.endswith((".toml", ".json")):
        return "other"
    head = p.read_bytes()[:200].lstrip()
    if head.startswith((b"<?xml", b"<calibration")):
        return "qualisys"
    raise MotionFileError(
        "unknown rig format: expected a Qualisys .qca.txt, EasyMocap intri.yml / extri.yml (or their folder), "
        "an aniposelib / Pose2Sim .toml or a .json list of cameras",
        p,
    )


def _easymocap_pair(p: Path) -> tuple[Path, Path]:
    folder = p if p.is_dir() else p.parent
    suffix = ".yaml" if p.name.lower().endswith(".yaml") else ".yml"
    intri, extri = folder / f"intri{suffix}", folder / f"extri{suffix}"
    for f in (intri, extri):
        if not f.is_file():
            raise MotionFileError(f"an EasyMocap rig needs intri{suffix} and extri{suffix} side by side", f)
    return intri, extri


def _check_intrinsics(cam: Camera, path: Path) -> None:
    """A clear error for intrinsics no lens has (unit mistakes, swapped fields)."""
    fx, fy, cx, cy = cam.K[0, 0], cam.K[1, 1], cam.K[0, 2], cam.K[1, 2]
    if not 1.0 / MAX_ASPECT <= fx / fy <= MAX_ASPECT:
        raise MotionFileError(f"camera {cam.name!r}: impossible intrinsics: fx = {fx:g}, fy = {fy:g} px", path)
    if not (0 <= cx <= cam.width and 0 <= cy <= cam.height):
        raise MotionFileError(
            f"camera {cam.name!r}: impossible intrinsics: principal point ({cx:g}, {cy:g}) px outside "
            f"its {cam.width} x {cam.height} image",
            path,
        )


# ------------------------------------------------------------------------- Qualisys
def read_qualisys(path: str | Path) -> list[Camera]:
    """The active cameras of a Qualisys calibration (``.qca.txt``), in OpenCV's conventions,
    metres (see the module notes)."""
    p = Path(path)
    try:
        root = ET.fromstring(p.read_bytes())
    except ET.ParseError as exc:
        raise MotionFileError(f"not a Qualisys calibration (XML): {exc}", p, exc.position[0]) from None
    if root.tag != "calibration":
        raise MotionFileError(f"not a Qualisys calibration: the root element is <{root.tag}>, not <calibration>", p)
    cams = []
    for i, el in enumerate(root.findall("cameras/camera")):
        name = el.get("serial") or f"camera {i + 1}"
        if el.get("active", "1").strip() == "0":
            continue
        cams.append(_qualisys_camera(el, name, p))
    if not cams:
        raise MotionFileError("no active <camera> in the Qualisys calibration", p)
    return cams


def _qualisys_camera(el: ET.Element, name: str, path: Path) -> Camera:
    def part(tag: str) -> ET.Element:
        found = el.find(tag)
        if found is None:
            raise MotionFileError(f"camera {name!r}: no <{tag}>", path)
        return found

    def num(node: ET.Element, attr: str, default: float | None = None) -> float:
        text = node.get(attr)
        if text is None:
            if default is not None:
                return default
            raise MotionFileError(f"camera {name!r}: <{node.tag}> lacks {attr}", path)
        try:
            value = float(text)
        except ValueError:
            raise MotionFileError(f"camera {name!r}: <{node.tag}> {attr}={text!r} is not a number", path) from None
        if not np.isfinite(value):
            raise MotionFileError(f"camera {name!r}: <{node.tag}> {attr} is not finite", path)
        return value

    fov, intr, tr = part("fov_video"), part("intrinsic"), part("transform")
    scale = 1.0
    resolution = el.get("video_resolution")
    if resolution not in (None, "", "N/A"):
        m = re.fullmatch(r"\s*(\d+)p?\s*", resolution)
        if m is None or int(m.group(1)) <= 0:
            raise MotionFileError(f"camera {name!r}: video_resolution {resolution!r} is not like 1080p", path)
        scale = int(m.group(1)) / 1080.0
    left, top = num(fov, "left"), num(fov, "top")
    width = (num(fov, "right") - left + 1) * scale
    height = (num(fov, "bottom") - top + 1) * scale
    sub = QUALISYS_SUBPIXELS
    k = np.array(
        [
            [num(intr, "focalLengthU") / sub * scale, 0.0, (num(intr, "centerPointU") / sub - left) * scale],
            [0.0, num(intr, "focalLengthV") / sub * scale, (num(intr, "centerPointV") / sub - top) * scale],
            [0.0, 0.0, 1.0],
        ]
    )
    dist = (
        np.array(
            [
                num(intr, "radialDistortion1", 0.0),
                num(intr, "radialDistortion2", 0.0),
                num(intr, "tangentalDistortion1", 0.0),
                num(intr, "tangentalDistortion2", 0.0),
                num(intr, "radialDistortion3", 0.0),
            ]
        )
        / sub
    )
    rows = np.array([[num(tr, f"r{i}{j}") for j in (1, 2, 3)] for i in (1, 2, 3)])
    if not np.allclose(rows @ rows.T, np.eye(3), atol=1e-5) or np.linalg.det(rows) < 0:
        raise MotionFileError(f"camera {name!r}: <transform> r11..r33 is not a rotation matrix", path)
    u, _, vt = np.linalg.svd(rows)  # the file's 16 digits, made exactly orthonormal
    r = QUALISYS_TO_OPENCV @ (u @ vt)
    centre = np.array([num(tr, a) for a in "xyz"]) / 1000.0
    if width < 1 or height < 1:
        raise MotionFileError(f"camera {name!r}: <fov_video> is empty ({width:g} x {height:g})", path)
    return _camera(
        path,
        K=k,
        R_cam_world=r,
        t_cam_world=-r @ centre,
        width=round(width),
        height=round(height),
        dist=dist,
        name=name,
    )


# ------------------------------------------------------------------------- EasyMocap
def read_easymocap(intri: str | Path, extri: str | Path, notes: list[str] | None = None) -> list[Camera]:
    """The cameras of an EasyMocap ``intri.yml`` / ``extri.yml`` pair (see the module notes);
    what had to be assumed is appended to ``notes``."""
    pi, pe = Path(intri), Path(extri)
    a = _parse_opencv_yaml(pi.read_text(errors="replace"), pi)
    b = _parse_opencv_yaml(pe.read_text(errors="replace"), pe)
    names = a.get("names")
    if not isinstance(names, list) or not names:
        raise MotionFileError("no camera names (a 'names' list)", pi)
    cams = []
    guessed = []
    for n in names:
        k = _matrix(a.get(f"K_{n}"), pi, f"K_{n}", (3, 3))
        dist = _matrix(a[f"dist_{n}"], pi, f"dist_{n}") if f"dist_{n}" in a else None
        if f"Rot_{n}" in b:
            r = _matrix(b[f"Rot_{n}"], pe, f"Rot_{n}", (3, 3))
        elif f"R_{n}" in b:
            r = Rotation.from_rotvec(_matrix(b[f"R_{n}"], pe, f"R_{n}", (3,))).as_matrix()
        else:
            raise MotionFileError(f"camera {n!r}: no R_{n} (or Rot_{n})", pe)
        t = _matrix(b.get(f"T_{n}"), pe, f"T_{n}", (3,))
        if f"W_{n}" in a and f"H_{n}" in a:
            try:
                width, height = int(float(a[f"W_{n}"])), int(float(a[f"H_{n}"]))
            except (TypeError, ValueError):
                raise MotionFileError(f"camera {n!r}: W_{n} / H_{n} are not numbers", pi) from None
        else:
            width, height = max(1, round(2 * k[0, 2])), max(1, round(2 * k[1, 2]))
            guessed.append(str(n))
        cams.append(_camera(pi, K=k, R_cam_world=r, t_cam_world=t, width=width, height=height, dist=dist, name=str(n)))
    if guessed and notes is not None:
        notes.append(
            f"{pi.name} gives no image size for camera(s) {', '.join(guessed)}: taken as twice the principal point"
        )
    return cams
