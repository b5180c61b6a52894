"""Forward kinematics and FK + Jacobian throughput on the CMU skeleton.

Prints frames/s of the compiled batched kernels side by side with the plain reference
implementation, run in the same process on the same frames. Also prints the throughput of
3-frame calls, the shape the sliding-window tracker uses.

    python benchmarks/bench_kinematics.py [--frames 300] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import time

from eigenmotion import data, load_motion
from eigenmotion.kinematics import forward, forward_reference, forward_with_jacobian, jacobian_reference


def rate(fn, frames: int, min_time: float = 0.5) -> float:
    fn()  # compile / warm up
    n, start = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_time:
            return n * frames / elapsed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--json")
    args = ap.parse_args()
    m = load_motion(data.trial("07_01").path)[: args.frames]
    s, t, r, a = m.skeleton, m.root_position, m.root_rotation, m.angles
    w = m[:3]
    small = (w.root_position, w.root_rotation, w.angles)
    ref_frames = min(len(m), 30)
    results = {
        "fk_fast": rate(lambda: forward(s, t, r, a), len(m)),
        "fk_reference": rate(lambda: forward_reference(s, t[:ref_frames], r[:ref_frames], a[:ref_frames]), ref_frames),
        "fk_jac_fast": rate(lambda: forward_with_jacobian(s, t, r, a), len(m)),
        "fk_jac_reference": rate(lambda: jacobian_reference(s, t[:10], r[:10], a[:10]), 10),
        "fk_jac_fast_3frame_calls": rate(lambda: forward_with_jacobian(s, *small), 3),
    }
    print(f"CMU skeleton 07.asf: {s.n_joints} joints, {s.n_dofs + 6} pose parameters, {len(m)} frames")
    print(f"{'':28s}{'fast (frames/s)':>18s}{'reference':>14s}{'ratio':>10s}")
    print(
        f"{'forward kinematics':28s}{results['fk_fast']:18,.0f}{results['fk_reference']:14,.0f}"
        f"{results['fk_fast'] / results['fk_reference']:10.0f}x"
    )
    print(
        f"{'FK + Jacobian':28s}{results['fk_jac_fast']:18,.0f}{results['fk_jac_reference']:14,.0f}"
        f"{results['fk_jac_fast'] / results['fk_jac_reference']:10.0f}x"
    )
    print(f"{'FK + Jacobian, 3-frame calls':28s}{results['fk_jac_fast_3frame_calls']:18,.0f}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(results, fh, indent=2)


if __name__ == "__main__":
    main()
