"""Batches of independent tasks: in this process, on a local process pool, on a Dask cluster."""

from __future__ import annotations

import json
import operator
import sys

import numpy as np
import pytest

from eigenmotion.batch import Task, TaskFailure, executor, failures, run_tasks
from eigenmotion.cli import main
from eigenmotion.evaluation import evaluate_sequences
from eigenmotion.pipelines import learn
from tests.conftest import bundled

DIVISIONS = [
    Task("a", operator.truediv, (1.0, 4.0)),
    Task("zero", operator.truediv, (1.0, 0.0)),
    Task("b", pow, (2, 10)),
]


@pytest.mark.parametrize("workers", [1, 2])
def test_tasks_come_back_in_order_and_a_failure_names_its_input(workers):
    seen = []
    out = run_tasks(DIVISIONS, workers=workers, progress=lambda done, total, name: seen.append((done, total, name)))
    assert out[0] == 0.25 and out[2] == 1024
    assert isinstance(out[1], TaskFailure) and out[1].name == "zero" and "ZeroDivisionError" in out[1].error
    assert failures(out) == [out[1]] and str(out[1]).startswith("zero: ZeroDivisionError")
    assert sorted(name for _, _, name in seen) == ["a", "b", "zero"] and [d for d, _, _ in seen] == [1, 2, 3]


def test_bad_worker_counts_and_a_missing_dask_are_refused(monkeypatch):
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="workers"), executor(bad):
            pass
    with pytest.raises(ValueError, match="not both"), executor(2, "tcp://localhost:8786"):
        pass
    monkeypatch.setitem(sys.modules, "distributed", None)  # as if the extra were not installed
    with pytest.raises(RuntimeError, match="extra 'cluster'"), executor(1, "tcp://localhost:8786"):
        pass


@pytest.fixture(scope="module")
def small_model():
    model, _ = learn([bundled("07_01"), bundled("08_01"), bundled("02_01")], "walk")
    return model


SEQUENCES = ["35_01", "08_01"]


def _numbers(results):
    return [(r.mean_3d_mm, r.mpjpe_mm, r.mean_2d_px, r.reinitialised) for r in results]


def test_a_pooled_evaluation_gives_the_serial_numbers(small_model):
    paths = [bundled(s) for s in SEQUENCES]
    serial = evaluate_sequences(small_model, paths, every=8)
    pooled = evaluate_sequences(small_model, paths, workers=2, every=8)
    assert not failures(serial) and not failures(pooled)
    assert _numbers(pooled) == _numbers(serial)
    np.testing.assert_array_equal(pooled[0].arrays["joints3d"], serial[0].arrays["joints3d"])


def test_a_dask_cluster_gives_the_serial_numbers(small_model):
    distributed = pytest.importorskip("distributed")
    paths = [bundled(s) for s in SEQUENCES]
    serial = evaluate_sequences(small_model, paths, every=8)
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        on_cluster = evaluate_sequences(small_model, paths, scheduler=client, every=8)
        failed = run_tasks(DIVISIONS, scheduler=cluster.scheduler_address)  # an address: its own client
    assert _numbers(on_cluster) == _numbers(serial)
    assert failed[0] == 0.25 and isinstance(failed[1], TaskFailure) and failed[1].name == "zero"


def test_evaluate_with_workers_writes_the_good_sequences_and_names_the_bad_one(small_model, tmp_path, capsys):
    model_file = tmp_path / "walk.npz"
    small_model.save(model_file)
    bad = tmp_path / "broken.bvh"
    bad.write_text("HIERARCHY\nROOT hips\n{\n")
    args = ["evaluate", str(model_file), str(bundled("35_01")), str(bad), "--every", "8", "--workers", "2"]
    code = main([*args, "--json", str(tmp_path / "out.json")])
    err = capsys.readouterr().err
    assert code == 1
    assert "broken.bvh" in err and "1 of 2 sequences failed" in err
    summary = json.loads((tmp_path / "out.json").read_text())
    assert [s["path"].split("/")[-1] for s in summary["sequences"]] == ["35_01.amc.gz"]
    assert summary["failed"][0]["name"] == "broken.bvh"
    # every sequence bad: an error, nothing written
    assert main(["evaluate", str(model_file), str(bad), "--json", str(tmp_path / "none.json")]) == 2
    assert not (tmp_path / "none.json").exists()
    assert main([*args[:-1], "0"]) == 2  # --workers 0


def test_learning_with_workers_gives_the_serial_model(tmp_path, monkeypatch):
    monkeypatch.setenv("EIGENMOTION_CACHE", "off")  # every file retargeted by a task, not read from a cache
    files = [bundled("07_01"), bundled("08_01"), bundled("02_01")]
    serial, rep = learn(files, "walk")
    pooled, rep2 = learn(files, "walk", workers=2)
    np.testing.assert_array_equal(pooled.pca.basis, serial.pca.basis)
    np.testing.assert_array_equal(pooled.pca.mean_, serial.pca.mean_)
    assert [s.trial for s in rep2.segments] == [s.trial for s in rep.segments]
    # a file no task could read is reported as learning always did: skipped with its reason
    bad = tmp_path / "broken.bvh"
    bad.write_text("HIERARCHY\nROOT hips\n{\n")
    with pytest.warns(UserWarning, match="broken.bvh"):
        _, rep3 = learn([*files, bad], "walk", workers=2)
    assert len(rep3.segments) == len(rep.segments)
