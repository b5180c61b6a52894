"""A batch of sequences through ``evaluate``'s batch path: in this process, on a local pool of
worker processes, and what a cluster would take.

    python benchmarks/batch_speed.py [--sequences 8] [--every 4] [--workers 2] [--dask] [--set-size 1000 --nodes 100]

The batch is the first ``--sequences`` bundled walks (30 fps with ``--every 4``), tracked and
refined in the lab protocol with a walk model of subjects 02, 07 and 08. The same batch runs
serially in this process and then on ``--workers`` processes (their start-up included); the
results are checked equal. ``--dask`` also runs it on a ``distributed.LocalCluster`` of as
many worker processes, and measures the scheduler's round trip per task on empty tasks. The
cluster estimate for ``--set-size`` sequences on ``--nodes`` nodes is arithmetic on these
measurements (per-sequence time / cores, plus the scheduler's overhead per task), not a run.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

from eigenmotion import data
from eigenmotion.batch import Task, failures, run_tasks
from eigenmotion.evaluation import evaluate_sequences
from eigenmotion.pipelines import learn


def _numbers(results):
    return [(r.mean_3d_mm, r.mpjpe_mm, r.reinitialised) for r in results]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sequences", type=int, default=8)
    ap.add_argument("--every", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--dask", action="store_true")
    ap.add_argument("--set-size", type=int, default=1000, help="sequences in the batch the cluster estimate is for")
    ap.add_argument("--nodes", type=int, default=100)
    ap.add_argument("--cores-per-node", type=int, default=2)
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    model, _ = learn([t.path for t in data.select("walk") if t.subject in {"02", "07", "08"}], "walk")
    paths = [t.path for t in data.select("walk")][: args.sequences]
    print(f"batch: {len(paths)} walks at every {args.every}: {', '.join(p.name.split('.')[0] for p in paths)}")
    print(f"machine: {os.cpu_count()} cores")

    t0 = time.perf_counter()
    serial = evaluate_sequences(model, paths, every=args.every)
    t_serial = time.perf_counter() - t0
    frames = sum(r.frames for r in serial)
    assert not failures(serial), failures(serial)
    print(
        f"serial, this process      : {t_serial:6.1f} s  ({frames / t_serial:.0f} frames/s, {t_serial / len(paths):.2f} s a sequence)"
    )

    t0 = time.perf_counter()
    pooled = evaluate_sequences(model, paths, workers=args.workers, every=args.every)
    t_pool = time.perf_counter() - t0
    same = _numbers(pooled) == _numbers(serial)
    print(
        f"{args.workers} worker processes        : {t_pool:6.1f} s  ({frames / t_pool:.0f} frames/s)  "
        f"speed-up {t_serial / t_pool:.2f}x  results identical: {same}"
    )

    overhead = 0.0
    if args.dask:
        import distributed

        with (
            distributed.LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None) as cluster,
            distributed.Client(cluster) as client,
        ):
            t0 = time.perf_counter()
            on_cluster = evaluate_sequences(model, paths, scheduler=client, every=args.every)
            t_dask = time.perf_counter() - t0
            print(
                f"Dask LocalCluster, {args.workers} procs : {t_dask:6.1f} s  speed-up {t_serial / t_dask:.2f}x  "
                f"results identical: {_numbers(on_cluster) == _numbers(serial)}"
            )
            empty = [Task(f"empty{k}", abs, (k,)) for k in range(200)]
            run_tasks(empty[:20], scheduler=client)  # warm
            t0 = time.perf_counter()
            run_tasks(empty, scheduler=client)
            overhead = (time.perf_counter() - t0) / len(empty)
            print(f"scheduler round trip per empty task: {1e3 * overhead:.1f} ms")

    per_seq = t_serial / len(paths)
    cores = args.nodes * args.cores_per_node
    estimate = args.set_size * per_seq / cores + args.set_size * overhead
    print(
        f"estimate: {args.set_size} such sequences on {args.nodes} nodes x {args.cores_per_node} cores "
        f"= {estimate:.0f} s ({per_seq:.2f} s a sequence on one core here"
        + (f", {1e3 * overhead:.1f} ms scheduler overhead a task" if args.dask else ", scheduler overhead not measured")
        + ")"
    )


if __name__ == "__main__":
    main()
