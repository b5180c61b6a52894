"""Acclaim ASF (skeleton) and AMC (motion) files, as the CMU database uses them.

An ASF bone is a segment from its parent's distal end to its own distal end; its rotation
moves its own end (skeleton convention ``"own"``). ``length 0.45`` in ``:units`` means one
file unit is 1/0.45 inch. Angles of ``dof rx ry rz`` are stored as ``rz, ry, rx``
(product order, see :mod:`eigenmotion.glossary`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MotionFileError
from ..glossary import METRES_PER_INCH
from ..motion import Motion
from ..rotations import euler_to_matrix
from ..skeleton import Skeleton
from ._text import Line, floats, lines_of, read_text, to_float, vec3

_ROT = {"rx": "x", "ry": "y", "rz": "z"}


@dataclass
class _Bone:
    name: str
    line: int
    direction: np.ndarray = field(default_factory=lambda: np.zeros(3))
    length: float = 0.0
    axis: np.ndarray = field(default_factory=lambda: np.zeros(3))
    axis_order: str = "XYZ"
    dof: list[str] = field(default_factory=list)
    limits: list[tuple[float, float]] = field(default_factory=list)


def _axis_matrix(angles_deg: np.ndarray, order: str, to_rad: float) -> np.ndarray:
    """ASF ``axis a b c XYZ``: rotate about X first, then Y, then Z (fixed axes)."""
    order = order.lower()
    values = dict(zip(order, angles_deg, strict=True))
    product = order[::-1]
    return euler_to_matrix([values[a] * to_rad for a in product], product)


def read_asf(path: str | Path) -> Skeleton:
    """Read an ASF skeleton file into a :class:`Skeleton` (metres, radians)."""
    lines = lines_of(read_text(path))
    scale = METRES_PER_INCH  # ASF default unit is the inch
    to_rad = np.pi / 180.0
    root_order: list[str] = ["tx", "ty", "tz", "rx", "ry", "rz"]
    root_axis = "XYZ"
    root_orientation = np.zeros(3)
    bones: dict[str, _Bone] = {}
    hierarchy: dict[str, list[str]] = {}
    section = ""
    bone: _Bone | None = None
    pending_limits = 0
    for ln in lines:
        w = ln.words
        key = w[0].lower()
        if key.startswith(":"):
            section = key
            continue
        if section == ":units":
            if key == "length" and len(w) > 1:
                unit = to_float(w[1], path, ln.number, "units length")
                if unit <= 0:
                    raise MotionFileError("units length must be positive", path, ln.number)
                scale = METRES_PER_INCH / unit
            elif key == "angle" and len(w) > 1:
                to_rad = 1.0 if w[1].lower().startswith("rad") else np.pi / 180.0
        elif section == ":root":
            if key == "order":
                root_order = [x.lower() for x in w[1:]]
                if any(o not in ("tx", "ty", "tz", "rx", "ry", "rz") for o in root_order):
                    raise MotionFileError(f"root order {' '.join(w[1:])!r} has unknown channels", path, ln.number)
            elif key == "axis" and len(w) > 1:
                root_axis = w[1].upper()
                if sorted(root_axis) != ["X", "Y", "Z"]:
                    raise MotionFileError(f"root axis {w[1]!r} is not a permutation of XYZ", path, ln.number)
            elif key == "orientation":
                root_orientation = np.array(vec3(w[1:], path, ln.number, "root orientation"))
        elif section == ":bonedata":
            if key == "begin":
                bone = _Bone(name="", line=ln.number)
            elif key == "end":
                if bone is None or not bone.name:
                    raise MotionFileError("bone block without a name", path, ln.number)
                if len(bone.limits) not in (0, len(bone.dof)):
                    raise MotionFileError(
                        f"bone {bone.name!r}: {len(bone.limits)} limits for {len(bone.dof)} dofs", path, ln.number
                    )
                bones[bone.name] = bone
                bone = None
            elif bone is None:
                raise MotionFileError(f"{w[0]!r} outside a begin/end bone block", path, ln.number)
            elif key == "name":
                bone.name = w[1] if len(w) > 1 else ""
            elif key == "direction":
                bone.direction = np.array(vec3(w[1:], path, ln.number, "direction"))
            elif key == "length":
                if len(w) < 2:
                    raise MotionFileError("length needs a number", path, ln.number)
                bone.length = to_float(w[1], path, ln.number, "length")
            elif key == "axis":
                if len(w) < 5:
                    raise MotionFileError("axis needs 3 numbers and an order", path, ln.number)
                bone.axis = np.array(floats(w[1:4], path, ln.number, "axis"))
                bone.axis_order = w[4].upper()
                if sorted(bone.axis_order) != ["X", "Y", "Z"]:
                    raise MotionFileError(f"axis order {w[4]!r} is not a permutation of XYZ", path, ln.number)
            elif key == "dof":
                for d in w[1:]:
                    if d.lower() not in _ROT:
                        raise MotionFileError(
                            f"bone {bone.name!r}: dof {d!r} is not supported (only rx, ry, rz)", path, ln.number
                        )
                bone.dof = [d.lower() for d in w[1:]]
                pending_limits = len(bone.dof)
            elif key.startswith("limits") or key.startswith("("):
                text = ln.text[len("limits") :] if key.startswith("limits") else ln.text
                nums = text.replace("(", " ").replace(")", " ").split()
                if len(nums) != 2:
                    raise MotionFileError("a limit needs two numbers '(lo hi)'", path, ln.number)
                lo, hi = (_limit(x, path, ln.number) for x in nums)
                if pending_limits <= 0:
                    raise MotionFileError("more limits than dofs", path, ln.number)
                bone.limits.append((lo * to_rad, hi * to_rad))
                pending_limits -= 1
        elif section == ":hierarchy":
            if key in ("begin", "end"):
                continue
            hierarchy.setdefault(w[0], []).extend(w[1:])
    if "root" not in hierarchy and not bones:
        raise MotionFileError("no :bonedata / :hierarchy found; not an ASF file?", path)
    return _build_skeleton(path, bones, hierarchy, root_order, root_axis, root_orientation, scale, to_rad)


def _limit(word: str, path, line: int) -> float:
    lw = word.lower()
    if lw in ("-inf", "inf", "+inf"):
        return float(lw)
    return to_float(word, path, line, "limits")


def _build_skeleton(path, bones, hierarchy, root_order, root_axis, root_orientation, scale, to_rad) -> Skeleton:
    rot_order = [_ROT[o] for o in root_order if o in _ROT]
    if sorted(rot_order) != ["x", "y", "z"]:
        raise MotionFileError(f"root order {' '.join(root_order)!r} must hold rx, ry and rz", path)
    names = ["root"]
    parents = [-1]
    offsets = [np.zeros(3)]
    axes = ["".join(rot_order[::-1])]
    pre = [_axis_matrix(root_orientation, root_axis, to_rad)]
    limits: list[tuple[float, float]] = []

    def visit(name: str, idx: int, depth: int) -> None:
        if depth > len(bones) + 1:
            raise MotionFileError(f"the :hierarchy has a cycle through {name!r}", path)
        for child in hierarchy.get(name, []):
            if child not in bones:
                raise MotionFileError(f"hierarchy names bone {child!r} that :bonedata does not define", path)
            if child in names:
                raise MotionFileError(f"bone {child!r} appears twice in the hierarchy", path)
            b = bones[child]
            names.append(child)
            parents.append(idx)
            norm = np.linalg.norm(b.direction)
            offsets.append((b.direction / norm if norm > 0 else b.direction) * b.length * scale)
            axes.append("".join(_ROT[d] for d in reversed(b.dof)))
            pre.append(_axis_matrix(b.axis, b.axis_order, to_rad))
            limits.extend((b.limits or [(-np.inf, np.inf)] * len(b.dof))[::-1])
            visit(child, len(names) - 1, depth + 1)

    visit("root", 0, 0)
    missing = set(bones) - set(names)
    if missing:
        raise MotionFileError(f"bones not reachable from root in :hierarchy: {', '.join(sorted(missing))}", path)
    return Skeleton(
        names=tuple(names),
        parents=np.array(parents),
        offsets=np.array(offsets),
        joint_axes=tuple(axes),
        pre_rotations=np.array(pre),
        limits=np.array(limits).reshape(-1, 2),
        convention="own",
        family="acclaim",
        source_unit=scale,
        source_root_channels=tuple(root_order),
    )


def read_amc(path: str | Path, skeleton: Skeleton, fps: float = 120.0) -> Motion:
    """Read AMC frames for ``skeleton`` (from :func:`read_asf`)."""
    lines = lines_of(read_text(path))
    to_rad = np.pi / 180.0
    scale = skeleton.source_unit
    root_order = list(skeleton.source_root_channels) or ["tx", "ty", "tz", "rx", "ry", "rz"]
    name_to_joint = {n: j for j, n in enumerate(skeleton.names)}
    frames: list[tuple[int, dict[str, Line]]] = []
    for ln in lines:
        w = ln.words
        if w[0].startswith(":"):
            if w[0].upper().startswith(":RAD"):
                to_rad = 1.0
            continue
        if len(w) == 1 and w[0].isdigit():
            frames.append((ln.number, {}))
            continue
        if not frames:
            raise MotionFileError(f"{w[0]!r} before the first frame number", path, ln.number)
        if w[0] not in name_to_joint:
            raise MotionFileError(f"bone {w[0]!r} is not in the skeleton", path, ln.number)
        if w[0] in frames[-1][1]:
            raise MotionFileError(f"bone {w[0]!r} given twice in one frame", path, ln.number)
        frames[-1][1][w[0]] = ln
    if not frames:
        raise MotionFileError("no frames", path)
    n = len(frames)
    d = skeleton.n_dofs
    angles = np.zeros((n, d))
    root_pos = np.zeros((n, 3))
    root_rot = np.zeros((n, 3))
    root_axes = skeleton.root_axes
    for f, (frame_line, bones) in enumerate(frames):
        for j, name in enumerate(skeleton.names):
            axes = skeleton.joint_axes[j]
            if j > 0 and not axes:
                if name in bones:
                    raise MotionFileError(
                        f"bone {name!r} has no dof in the ASF but values here", path, bones[name].number
                    )
                continue
            if name not in bones:
                raise MotionFileError(f"frame {f + 1} (line {frame_line}) lacks bone {name!r}", path, frame_line)
            ln = bones[name]
            vals = ln.words[1:]
            if j == 0:
                if len(vals) != len(root_order):
                    raise MotionFileError(f"root needs {len(root_order)} values, got {len(vals)}", path, ln.number)
                for chan, word in zip(root_order, vals, strict=True):
                    v = to_float(word, path, ln.number, f"root {chan}")
                    if chan[0] == "t":
                        root_pos[f, "xyz".index(chan[1])] = v * scale
                    else:
                        root_rot[f, root_axes.index(chan[1])] = v * to_rad
                continue
            if len(vals) != len(axes):
                raise MotionFileError(f"bone {name!r} needs {len(axes)} values, got {len(vals)}", path, ln.number)
            s = skeleton.dof_start[j]
            nums = floats(vals, path, ln.number, f"bone {name}")
            angles[f, s : s + len(axes)] = np.array(nums[::-1]) * to_rad
    return Motion(skeleton, root_pos, root_rot, angles, fps=fps, source=str(path))


def load_acclaim(amc_path: str | Path, skeleton: Skeleton | str | Path | None = None, fps: float = 120.0) -> Motion:
    """An AMC file with its ASF: given, or found beside it (``07.asf`` for ``07_01.amc``)."""
    amc_path = Path(amc_path)
    if skeleton is None:
        skeleton = find_asf(amc_path)
    if not isinstance(skeleton, Skeleton):
        skeleton = read_asf(skeleton)
    return read_amc(amc_path, skeleton, fps=fps)


def find_asf(amc_path: Path) -> Path:
    """The ASF beside an AMC: ``<subject>.asf`` or the only ``.asf`` in the folder."""
    stem = amc_path.name.split(".")[0]
    folder = amc_path.parent
    subject = stem.split("_")[0]
    for cand in (folder / f"{subject}.asf", folder / f"{subject}.asf.gz"):
        if cand.is_file():
            return cand
    found = sorted(list(folder.glob("*.asf")) + list(folder.glob("*.asf.gz")))
    if len(found) == 1:
        return found[0]
    raise MotionFileError(
        f"no ASF skeleton found for this AMC (looked for {subject}.asf"
        + (f"; {len(found)} .asf files in the folder" if found else "")
        + f"); put the subject's ASF file beside it as {subject}.asf (in Python: load_motion(path, skeleton=ASF))",
        amc_path,
    )
