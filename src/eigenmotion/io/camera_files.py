"""Camera files: eigenmotion JSON, OpenCV FileStorage YAML / JSON, and multi-camera TOML rigs
(aniposelib layout: one table per camera with ``size``, ``matrix``, ``distortions``,
``rotation`` as a Rodrigues vector and ``translation``)."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from ..cameras import Camera
from ..errors import MotionFileError


def _camera(path, **kw) -> Camera:
    try:
        return Camera(**kw)
    except (ValueError, TypeError) as exc:
        raise MotionFileError(f"camera {kw.get('name', 'cam')!r}: impossible camera: {exc}", path) from exc


def _matrix(value, path, field: str, shape=None) -> np.ndarray:
    """A matrix given as nested lists, a flat list, or an OpenCV {rows, cols, data} node."""
    if value is None:
        raise MotionFileError(f"camera file lacks {field}", path)
    try:
        a = np.asarray(value["data"] if isinstance(value, dict) and "data" in value else value, float)
    except (TypeError, ValueError) as exc:
        raise MotionFileError(f"{field} is not a matrix of numbers ({exc})", path) from exc
    if shape is not None:
        if a.size != int(np.prod(shape)):
            raise MotionFileError(f"{field} needs {int(np.prod(shape))} numbers, got {a.size}", path)
        a = a.reshape(shape)
    if not np.all(np.isfinite(a)):
        raise MotionFileError(f"{field} holds NaN or inf", path)
    return a


def _from_opencv_fields(d: dict, path) -> Camera:
    k = _matrix(d.get("camera_matrix", d.get("K")), path, "camera_matrix", (3, 3))
    dist = d.get("distortion_coefficients", d.get("dist"))
    if "R" in d:
        r = _matrix(d["R"], path, "R", (3, 3))
    elif "rvec" in d:
        r = Rotation.from_rotvec(_matrix(d["rvec"], path, "rvec", (3,))).as_matrix()
    else:
        r = np.eye(3)
    t = _matrix(d.get("T", d.get("tvec", d.get("t", [0, 0, 0]))), path, "t", (3,))
    posed = any(key in d for key in ("R", "rvec", "T", "tvec", "t")) and d.get("posed", True) is not False
    width = int(d.get("image_width", d.get("width", 640)))
    height = int(d.get("image_height", d.get("height", 480)))
    return _camera(
        path,
        K=k,
        R_cam_world=r,
        t_cam_world=t,
        width=width,
        height=height,
        dist=None if dist is None else _matrix(dist, path, "distortion"),
        name=str(d.get("name", "cam")),
        posed=posed,
    )


def _parse_opencv_yaml(text: str, path) -> dict:
    """The subset of OpenCV FileStorage YAML that calibration files use: scalars, matrices and
    sequences of strings (block ``- item`` lines or inline ``[a, b]``, e.g. EasyMocap's camera names)."""
    out: dict = {}
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].split("#", 1)[0].rstrip()
        i += 1
        if not line.strip() or line.startswith("%") or line.strip() == "---":
            continue
        m = re.match(r"^(\w+)\s*:\s*(.*)$", line)
        if not m:
            raise MotionFileError(f"cannot read {line.strip()!r}", path, i)
        key, rest = m.group(1), m.group(2).strip()
        if rest.startswith("[") and rest.endswith("]"):  # an inline sequence
            out[key] = [_yaml_string(v) for v in rest[1:-1].split(",") if v.strip()]
            continue
        following = next((ln.strip() for ln in lines[i:] if ln.strip()), "")
        if rest == "" and following.startswith("-"):  # a block sequence (EasyMocap's camera names)
            items = []
            while i < len(lines) and (lines[i].strip().startswith("-") or not lines[i].strip()):
                if lines[i].strip():
                    items.append(_yaml_string(lines[i].split("#", 1)[0].strip()[1:]))
                i += 1
            out[key] = items
            continue
        if rest.startswith("!!opencv-matrix") or rest == "":
            node: dict = {}
            while i < len(lines) and (lines[i].startswith(" ") or not lines[i].strip()):
                sub = lines[i].strip()
                i += 1
                if not sub:
                    continue
                sm = re.match(r"^(\w+)\s*:\s*(.*)$", sub)
                if not sm:
                    raise MotionFileError(f"cannot read {sub!r}", path, i)
                value = sm.group(2).strip()
                if value.startswith("[") and not value.endswith("]"):
                    while i < len(lines) and not value.endswith("]"):
                        value += " " + lines[i].strip()
                        i += 1
                node[sm.group(1)] = value
            try:
                out[key] = {
                    "rows": int(node["rows"]),
                    "cols": int(node["cols"]),
                    "data": [float(v) for v in node["data"].strip("[]").replace(",", " ").split()],
                }
            except (KeyError, ValueError) as exc:
                raise MotionFileError(f"matrix {key!r} is malformed ({exc})", path, i) from exc
        else:
            out[key] = _yaml_scalar(rest)
    return out


def _yaml_string(text: str) -> str:
    return text.strip().strip("\"'")


def _yaml_scalar(text: str) -> float | str:
    """A number, or a string without its quotes."""
    text = text.strip()
    if re.match(r"^[-+0-9.eE]+$", text):
        try:
            return float(text)
        except ValueError:
            pass
    return _yaml_string(text)


def read_cameras(path: str | Path) -> list[Camera]:
    p = Path(path)
    if not p.is_file():
        raise MotionFileError("camera file not found", p)
    suffix = p.suffix.lower()
    text = p.read_text(errors="replace")
    if suffix == ".toml":
        try:
            d = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise MotionFileError(f"not TOML: {exc}", p) from exc
        cams = []
        for key, c in d.items():
            if not isinstance(c, dict) or "matrix" not in c:
                continue
            size = c.get("size", [640, 480])
            cams.append(
                _camera(
                    p,
                    K=_matrix(c["matrix"], p, f"{key}.matrix", (3, 3)),
                    R_cam_world=Rotation.from_rotvec(
                        _matrix(c.get("rotation", [0, 0, 0]), p, f"{key}.rotation", (3,))
                    ).as_matrix(),
                    t_cam_world=_matrix(c.get("translation", [0, 0, 0]), p, f"{key}.translation", (3,)),
                    width=int(size[0]),
                    height=int(size[1]),
                    dist=_matrix(c["distortions"], p, f"{key}.distortions") if "distortions" in c else None,
                    name=str(c.get("name", key)),
                    posed="rotation" in c or "translation" in c,
                )
            )
        if not cams:
            raise MotionFileError("no camera tables (with 'matrix') in the TOML file", p)
        return cams
    if suffix in (".yml", ".yaml"):
        return [_from_opencv_fields(_parse_opencv_yaml(text, p), p)]
    try:
        d = json.loads(text)
    except json.JSONDecodeError as exc:
        raise MotionFileError(f"not JSON: {exc.msg}", p, exc.lineno) from exc
    items = d if isinstance(d, list) else [d]
    cams = []
    for item in items:
        if not isinstance(item, dict) or not ("K" in item or "camera_matrix" in item):
            raise MotionFileError("camera JSON needs K (or camera_matrix), R (or rvec) and t (or tvec)", p)
        cams.append(_from_opencv_fields(item, p))
    return cams


def write_cameras(path: str | Path, cameras: list[Camera]) -> Path:
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".toml":
        parts = []
        for i, c in enumerate(cameras):
            rv = Rotation.from_matrix(c.R_cam_world).as_rotvec()
            dist = c.dist if c.dist is not None else np.zeros(5)
            parts.append(
                f'[cam_{i}]\nname = "{c.name}"\nsize = [{c.width}, {c.height}]\n'
                f"matrix = {json.dumps(c.K.tolist())}\ndistortions = {json.dumps(dist.tolist())}\n"
                f"rotation = {json.dumps(rv.tolist())}\ntranslation = {json.dumps(c.t_cam_world.tolist())}\n"
            )
        text = "\n".join(parts)
    elif suffix in (".yml", ".yaml"):
        if len(cameras) != 1:
            raise ValueError("an OpenCV YAML file holds one camera")
        c = cameras[0]

        def mat(name, a):
            a = np.atleast_2d(a)
            return (
                f"{name}: !!opencv-matrix\n   rows: {a.shape[0]}\n   cols: {a.shape[1]}\n   dt: d\n"
                f"   data: [ {', '.join(repr(float(v)) for v in a.reshape(-1))} ]\n"
            )

        dist = c.dist if c.dist is not None else np.zeros(5)
        text = (
            f"%YAML:1.0\n---\nimage_width: {c.width}\nimage_height: {c.height}\n"
            + mat("camera_matrix", c.K)
            + mat("distortion_coefficients", dist[None])
            + mat("R", c.R_cam_world)
            + mat("T", c.t_cam_world[:, None])
        )
    else:
        text = json.dumps([c.to_dict() for c in cameras] if len(cameras) > 1 else cameras[0].to_dict(), indent=2)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(p)
    return p


def read_camera(path: str | Path, name: str | None = None) -> Camera:
    """One camera of a file: the first, or the one called ``name`` in a rig."""
    cams = read_cameras(path)
    if name is None:
        return cams[0]
    for c in cams:
        if c.name == name:
            return c
    raise MotionFileError(f"no camera named {name!r} (cameras: {', '.join(c.name for c in cams)})", path)


def write_camera(path: str | Path, camera: Camera) -> Path:
    """Write one camera (JSON, OpenCV YAML or a one-camera TOML rig, by the suffix)."""
    return write_cameras(path, [camera])
