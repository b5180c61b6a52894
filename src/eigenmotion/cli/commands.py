"""Sub-commands. Each ``register_*`` adds one parser whose ``run`` does the work."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..io import find_motion_files, load_motion


def motion_summary(path: Path) -> dict:
    m = load_motion(path)
    pos = m.positions()
    lo, hi = pos.reshape(-1, 3).min(0), pos.reshape(-1, 3).max(0)
    return {
        "path": str(path),
        "family": m.skeleton.family,
        "joints": m.joint_names,
        "n_joints": len(m.joint_names),
        "dof": m.skeleton.n_dofs + 6,
        "frames": len(m),
        "fps": m.fps,
        "duration_s": round(m.duration, 6),
        "extent_m": {"min": lo.round(4).tolist(), "max": hi.round(4).tolist(), "size": (hi - lo).round(4).tolist()},
    }


def _info(args) -> int:
    files = find_motion_files(args.paths)
    summaries = [motion_summary(f) for f in files]
    if args.json:
        print(json.dumps(summaries if len(summaries) != 1 else summaries[0], indent=2))
        return 0
    for s in summaries:
        size = np.array(s["extent_m"]["size"])
        print(f"{s['path']}")
        print(f"  family   {s['family']}")
        print(f"  joints   {s['n_joints']}: {' '.join(s['joints'])}")
        print(f"  dof      {s['dof']} (6 root + {s['dof'] - 6} joint angles)")
        print(f"  frames   {s['frames']} at {s['fps']:g} fps = {s['duration_s']:.2f} s")
        print(f"  extent   {size[0]:.2f} x {size[1]:.2f} x {size[2]:.2f} m (x, y, z)")
    return 0


def register_info(sub) -> None:
    p = sub.add_parser("info", help="what a motion file (or folder of them) holds")
    p.add_argument("paths", nargs="+", help="BVH / AMC files or folders")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=_info)


REGISTRY = [register_info]
