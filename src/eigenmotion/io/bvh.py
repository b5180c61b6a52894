"""BVH (Biovision hierarchy) reading and writing.

Any channel order is read; rotations are stored in the order the file lists them (product
order). Lengths are converted to metres: give ``unit`` or let the reader infer it from the
rest-pose size. End sites become joints named ``<parent>_end``.
"""

from __future__ import annotations

import io as _io
from pathlib import Path

import numpy as np

from ..errors import MotionFileError
from ..glossary import METRES_PER_INCH
from ..kinematics import forward_with_frames
from ..motion import Motion
from ..rotations import matrix_to_euler
from ..skeleton import ROTVEC, Skeleton
from ._text import read_text, to_float

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": METRES_PER_INCH, "asf": METRES_PER_INCH / 0.45}
_CHANNELS = {
    "xposition": "tx",
    "yposition": "ty",
    "zposition": "tz",
    "xrotation": "x",
    "yrotation": "y",
    "zrotation": "z",
}


class _Tokens:
    """Whitespace tokens with their line numbers; braces are tokens of their own."""

    def __init__(self, text: str, path):
        self.path = path
        self.items: list[tuple[str, int]] = []
        for number, line in enumerate(text.splitlines(), start=1):
            for word in line.replace("{", " { ").replace("}", " } ").split():
                self.items.append((word, number))
        self.i = 0

    def peek(self) -> tuple[str, int]:
        if self.i >= len(self.items):
            last = self.items[-1][1] if self.items else 1
            raise MotionFileError("unexpected end of file", self.path, last)
        return self.items[self.i]

    def next(self) -> tuple[str, int]:
        tok = self.peek()
        self.i += 1
        return tok

    def expect(self, word: str) -> int:
        got, line = self.next()
        if got.upper() != word.upper():
            raise MotionFileError(f"expected {word!r}, found {got!r}", self.path, line)
        return line

    def number(self, field: str) -> float:
        word, line = self.next()
        return to_float(word, self.path, line, field)


def _infer_unit(span: float, path) -> float:
    """Metres per file unit from the rest pose's largest extent (a person is 1-2.5 m)."""
    for lo, hi, unit in (
        (0.5, 3.0, "m"),
        (14.0, 45.0, "asf"),
        (45.0, 80.0, "inch"),
        (80.0, 300.0, "cm"),
        (500.0, 3000.0, "mm"),
    ):
        if lo <= span <= hi:
            return UNITS[unit]
    raise MotionFileError(f"cannot infer the length unit (rest pose spans {span:g} file units); pass unit=", path)


def read_bvh(path: str | Path, unit: str | float | None = None) -> Motion:
    """Read a BVH file.

    Parameters
    ----------
    path : path
    unit : {"m", "cm", "mm", "inch", "asf"} or float, optional
        Length unit of the file (metres per unit when a float). Inferred when omitted.
    """
    tok = _Tokens(read_text(path), path)
    tok.expect("HIERARCHY")
    names: list[str] = []
    parents: list[int] = []
    offsets: list[list[float]] = []
    channels: list[list[str]] = []
    chan_lines: list[int] = []

    def joint(parent: int, name: str, line: int) -> None:
        if name in names:
            raise MotionFileError(f"joint name {name!r} used twice", path, line)
        idx = len(names)
        names.append(name)
        parents.append(parent)
        tok.expect("{")
        tok.expect("OFFSET")
        offsets.append([tok.number("OFFSET") for _ in range(3)])
        chans: list[str] = []
        word, ln = tok.peek()
        if word.upper() == "CHANNELS":
            tok.next()
            count_word, ln = tok.next()
            if not count_word.isdigit():
                raise MotionFileError(f"CHANNELS count {count_word!r} is not an integer", path, ln)
            for _ in range(int(count_word)):
                c, cl = tok.next()
                if c.lower() not in _CHANNELS:
                    raise MotionFileError(f"unknown channel {c!r}", path, cl)
                chans.append(_CHANNELS[c.lower()])
        channels.append(chans)
        chan_lines.append(ln)
        ends = 0
        while True:
            word, ln = tok.next()
            up = word.upper()
            if up == "}":
                return
            if up == "JOINT":
                child, cl = tok.next()
                joint(idx, child, cl)
            elif up == "END":
                tok.expect("SITE")
                ends += 1
                end_name = f"{name}_end" if ends == 1 else f"{name}_end{ends}"
                names.append(end_name)
                parents.append(idx)
                tok.expect("{")
                tok.expect("OFFSET")
                offsets.append([tok.number("End Site OFFSET") for _ in range(3)])
                tok.expect("}")
                channels.append([])
                chan_lines.append(ln)
            else:
                raise MotionFileError(f"expected JOINT, End Site or '}}', found {word!r}", path, ln)

    word, line = tok.next()
    if word.upper() != "ROOT":
        raise MotionFileError(f"expected ROOT, found {word!r}", path, line)
    root_name, line = tok.next()
    joint(-1, root_name, line)
    tok.expect("MOTION")
    tok.expect("FRAMES:")
    word, frames_line = tok.next()
    if not word.isdigit():
        raise MotionFileError(f"Frames: {word!r} is not a whole number", path, frames_line)
    n_frames = int(word)
    tok.expect("FRAME")
    tok.expect("TIME:")
    frame_time = tok.number("Frame Time")
    if frame_time <= 0:
        raise MotionFileError("Frame Time must be positive", path, tok.items[tok.i - 1][1])
    n_chan = sum(len(c) for c in channels)
    rest = tok.items[tok.i :]
    if len(rest) != n_frames * n_chan:
        last = rest[-1][1] if rest else frames_line
        raise MotionFileError(
            f"Frames: {n_frames} with {n_chan} channels needs {n_frames * n_chan} values, the file holds {len(rest)}"
            + (f" ({len(rest) / n_chan:.2f} frames)" if n_chan else ""),
            path,
            last,
        )
    data: np.ndarray = np.empty(len(rest))
    for k, (w, ln) in enumerate(rest):
        data[k] = to_float(w, path, ln, f"frame {k // max(n_chan, 1) + 1} channel {k % max(n_chan, 1) + 1}")
    data = data.reshape(n_frames, n_chan)
    return _assemble(path, names, parents, offsets, channels, chan_lines, data, frame_time, unit)


def _assemble(path, names, parents, offsets, channels, chan_lines, data, frame_time, unit) -> Motion:
    offsets_a = np.array(offsets, dtype=float)
    n_frames = len(data)
    root_chan = channels[0]
    root_rot = [c for c in root_chan if c in "xyz"]
    if len(root_rot) != len(set(root_rot)):
        raise MotionFileError("root repeats a rotation axis", path, chan_lines[0])
    root_axes = "".join(root_rot) + "".join(a for a in "xyz" if a not in root_rot)
    axes = [root_axes]
    col = 0
    cols: list[list[int]] = []
    for chans in channels:
        cols.append(list(range(col, col + len(chans))))
        col += len(chans)
    root_pos = np.zeros((n_frames, 3))
    root_rotation = np.zeros((n_frames, 3))
    for c, k in zip(root_chan, cols[0], strict=True):
        if c.startswith("t"):
            root_pos[:, "xyz".index(c[1])] = data[:, k]
        else:
            root_rotation[:, root_axes.index(c)] = np.deg2rad(data[:, k])
    angle_cols: list[int] = []
    for j in range(1, len(names)):
        rot = [c for c in channels[j] if c in "xyz"]
        if len(rot) != len(set(rot)):
            raise MotionFileError(f"joint {names[j]!r} repeats a rotation axis", path, chan_lines[j])
        axes.append("".join(rot))
        for c, k in zip(channels[j], cols[j], strict=True):
            if c in "xyz":
                angle_cols.append(k)
            else:
                values = data[:, k]
                if np.ptp(values) > 1e-6 * max(1.0, np.abs(values).max()):
                    raise MotionFileError(
                        f"joint {names[j]!r} has a varying {c} channel; only the root may translate",
                        path,
                        chan_lines[j],
                    )
                offsets_a[j, "xyz".index(c[1])] += values[0] if n_frames else 0.0
    angles = np.deg2rad(data[:, angle_cols]) if angle_cols else np.zeros((n_frames, 0))
    skel = Skeleton(tuple(names), np.array(parents), offsets_a, tuple(axes), family="bvh")
    if unit is None:
        rest = skel.rest_positions()
        scale = _infer_unit(float(np.ptp(rest, axis=0).max()), path)
    else:
        scale = UNITS[unit] if isinstance(unit, str) else float(unit)
    skel = skel.replace(offsets=offsets_a * scale, source_unit=scale)
    return Motion(skel, root_pos * scale, root_rotation, angles, fps=1.0 / frame_time, source=str(path))


# --------------------------------------------------------------------------- writer
_CH_NAME = {"x": "Xrotation", "y": "Yrotation", "z": "Zrotation"}


def write_bvh(motion: Motion, path: str | Path, unit: str | float = "cm", precision: int = 10) -> Path:
    """Write ``motion`` as BVH (any skeleton convention) and return the path.

    ASF-style skeletons (rotation moves a bone's own end) become one BVH joint per bone at the
    bone's start, with an End Site at each leaf bone's end; every point keeps its position.
    Channels with a constant pre-rotation are re-expressed as three Euler angles.
    """
    scale = UNITS[unit] if isinstance(unit, str) else float(unit)
    skel = motion.skeleton
    _, glob = forward_with_frames(skel, motion.root_position, motion.root_rotation, motion.angles)
    n = skel.n_joints
    identity_pre = [bool(np.allclose(skel.pre_rotations[j], np.eye(3), atol=1e-12)) for j in range(n)]
    # local rotation of every joint, frame by frame
    local = np.empty_like(glob)
    local[:, 0] = glob[:, 0]
    for j in range(1, n):
        local[:, j] = np.swapaxes(glob[:, skel.parents[j]], -1, -2) @ glob[:, j]

    def channel_values(j: int) -> tuple[str, np.ndarray]:
        if identity_pre[j] and skel.joint_axes[j] != ROTVEC:
            if j == 0:
                return skel.root_axes, motion.root_rotation
            s, e = skel.dof_start[j], skel.dof_start[j + 1]
            return skel.joint_axes[j], motion.angles[:, s:e]
        axes = skel.joint_axes[j] if len(skel.joint_axes[j]) == 3 else "zxy"
        return axes, matrix_to_euler(local[:, j], axes)

    buf = _io.StringIO()
    columns: list[np.ndarray] = []
    fmt = f"%.{precision}g"

    def num(v: float) -> str:
        return fmt % (0.0 if abs(v) < 1e-300 else v)

    def write_offset(depth: int, off: np.ndarray) -> None:
        buf.write("\t" * depth + "OFFSET " + " ".join(num(v / scale) for v in off) + "\n")

    def write_channels(depth: int, j: int, root: bool) -> None:
        axes, values = channel_values(j)
        names = (["Xposition", "Yposition", "Zposition"] if root else []) + [_CH_NAME[a] for a in axes]
        buf.write("\t" * depth + f"CHANNELS {len(names)} " + " ".join(names) + "\n")
        if root:
            columns.append((motion.root_position + 0.0) / scale)
        if len(axes):
            columns.append(np.rad2deg(values))

    kids = skel.children
    own = skel.convention == "own"

    def emit_parent_style(j: int, depth: int) -> None:
        pad = "\t" * depth
        if j > 0 and not kids[j] and not skel.joint_axes[j]:
            buf.write(pad + "End Site\n" + pad + "{\n")
            write_offset(depth + 1, skel.offsets[j])
            buf.write(pad + "}\n")
            return
        buf.write(pad + ("ROOT " if j == 0 else "JOINT ") + skel.names[j] + "\n" + pad + "{\n")
        write_offset(depth + 1, skel.offsets[j])
        write_channels(depth + 1, j, j == 0)
        for c in kids[j]:
            emit_parent_style(c, depth + 1)
        buf.write(pad + "}\n")

    def emit_own_style(j: int, depth: int, offset: np.ndarray) -> None:
        # BVH joint for bone j sits at the bone's start; its rotation moves the bone's end.
        pad = "\t" * depth
        buf.write(pad + ("ROOT " if j == 0 else "JOINT ") + skel.names[j] + "\n" + pad + "{\n")
        write_offset(depth + 1, offset)
        write_channels(depth + 1, j, j == 0)
        bone = skel.offsets[j] if j > 0 else np.zeros(3)
        for c in kids[j]:
            emit_own_style(c, depth + 1, bone)
        if not kids[j]:
            inner = pad + "\t"
            buf.write(inner + "End Site\n" + inner + "{\n")
            write_offset(depth + 2, bone)
            buf.write(inner + "}\n")
        buf.write(pad + "}\n")

    buf.write("HIERARCHY\n")
    if own:
        emit_own_style(0, 0, skel.offsets[0])
    else:
        emit_parent_style(0, 0)
    data = np.concatenate(columns, axis=1) if columns else np.zeros((len(motion), 0))
    buf.write(f"MOTION\nFrames: {len(motion)}\nFrame Time: {1.0 / motion.fps:.10g}\n")
    for row in data:
        buf.write(" ".join(num(v) for v in row) + "\n")
    out = Path(path)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(buf.getvalue())
    tmp.replace(out)  # never leave a half-written file where the user's file was
    return out
