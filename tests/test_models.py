"""PCA motion models: recovery of known eigen-motions, Q(m), sampling, derivatives, files."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

from eigenmotion import MotionFileError, data
from eigenmotion.models import MotionModel, PCAMotionModel
from eigenmotion.pipelines import learn


def synthetic(rng, m=3, s=16, d=5, n=40):
    mean = rng.normal(size=(s, d))
    basis, _ = np.linalg.qr(rng.normal(size=(s * d, m)))
    comps = basis.T.reshape(m, s, d)
    sd = np.array([3.0, 2.0, 1.0])[:m]
    alpha = rng.normal(size=(n, m)) * sd
    return mean, comps, alpha, mean + np.tensordot(alpha, comps, axes=(1, 0))


def test_recovers_known_eigen_motions():
    rng = np.random.default_rng(1)
    _mean, comps, _alpha, x = synthetic(rng)
    model = PCAMotionModel(n_components=3).fit(x)
    np.testing.assert_allclose(model.mean_, x.mean(0), atol=1e-12)
    # same subspace: each true eigen-motion lies in the learned span
    learned = model.components_.reshape(3, -1)
    for c in comps.reshape(3, -1):
        assert np.linalg.norm(learned @ c) == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(model.reconstruct(x), x, atol=1e-9)
    assert model.q(3) == pytest.approx(1.0)


def test_q_is_monotone_and_ends_at_one():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(12, 8, 4))
    q = PCAMotionModel().fit(x).q()
    assert np.all(np.diff(q) >= -1e-15)
    assert q[-1] == pytest.approx(1.0)


def test_default_m_reaches_variance():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(30, 8, 4)) * np.linspace(3, 0.1, 32).reshape(8, 4)
    model = PCAMotionModel(variance=0.9).fit(x)
    m = model.n_components_
    assert model.q(m) >= 0.9 and (m == 1 or model.q(m - 1) < 0.9)


def test_sign_convention_is_deterministic():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(10, 6, 3))
    a = PCAMotionModel(n_components=3).fit(x).components_
    b = PCAMotionModel(n_components=3).fit(x[::-1].copy()).components_
    np.testing.assert_allclose(a, b, atol=1e-9)


@pytest.mark.parametrize("cyclic", [True, False])
def test_pose_derivatives_match_finite_differences(cyclic):
    rng = np.random.default_rng(5)
    model = PCAMotionModel(n_components=3, cyclic=cyclic).fit(rng.normal(size=(9, 12, 4)))
    mu = np.array([0.013, 0.4, 0.77, 0.99])
    alpha = rng.normal(size=3)
    ev = model.pose(mu, alpha)
    e = 1e-6
    num_mu = (model.pose(mu + e, alpha).pose - model.pose(mu - e, alpha).pose) / (2 * e)
    np.testing.assert_allclose(ev.d_mu, num_mu, atol=1e-6)
    for i in range(3):
        da = np.zeros(3)
        da[i] = e
        num = (model.pose(mu, alpha + da).pose - model.pose(mu, alpha - da).pose) / (2 * e)
        np.testing.assert_allclose(ev.d_alpha[:, :, i], num, atol=1e-7)


def test_pose_interpolates_the_samples_and_is_periodic():
    rng = np.random.default_rng(6)
    model = PCAMotionModel(n_components=2, cyclic=True).fit(rng.normal(size=(5, 10, 3)))
    mu = np.arange(10) / 10
    np.testing.assert_allclose(model.pose(mu, np.zeros(2)).pose, model.mean_, atol=1e-12)
    np.testing.assert_allclose(model.pose(mu + 3.0, np.zeros(2)).pose, model.mean_, atol=1e-12)


def test_sampling_is_seeded_and_follows_the_prior():
    rng = np.random.default_rng(7)
    model = PCAMotionModel(n_components=2).fit(rng.normal(size=(20, 6, 3)))
    a = model.sample_alpha(np.random.default_rng(42), 5)
    b = model.sample_alpha(np.random.default_rng(42), 5)
    np.testing.assert_array_equal(a, b)
    many = model.sample_alpha(np.random.default_rng(0), 20000)
    np.testing.assert_allclose(many.var(0), model.eigenvalues_[:2], rtol=0.05)
    assert model.log_prior(np.zeros(2)) > model.log_prior(np.ones(2) * 10)


@pytest.mark.parametrize("m", [1, 2, 5])
def test_log_density_is_the_ppca_gaussian(m):
    """PPCA (Tipping and Bishop): N(mean, W W^T + sigma^2 I) with W = U (Lambda - sigma^2)^(1/2),
    U the first m eigen-motions and sigma^2 the mean discarded eigenvalue per dimension."""
    from scipy.stats import multivariate_normal

    rng = np.random.default_rng(7)
    model = PCAMotionModel(n_components=m).fit(rng.normal(size=(20, 6, 3)))
    dim = model.mean_.size
    u = model.components_.reshape(m, dim).T
    lam = model.eigenvalues_
    s2 = lam[m:].sum() / (dim - m)
    assert model.noise_variance_ == pytest.approx(s2, rel=1e-12)
    w = u * np.sqrt(lam[:m] - s2)
    cov = w @ w.T + s2 * np.eye(dim)
    x = np.concatenate([model.mean_[None], model.motion(rng.normal(size=(3, m))), rng.normal(size=(4, 6, 3))])
    want = multivariate_normal(model.mean_.reshape(-1), cov).logpdf(x.reshape(len(x), -1))
    np.testing.assert_allclose(model.log_density(x), want, rtol=1e-10)
    np.testing.assert_allclose(model.log_density(x[0]), want[0], rtol=1e-10)  # one motion: a scalar


def test_too_few_motions_is_a_clear_error():
    with pytest.raises(ValueError, match="at least 2"):
        PCAMotionModel().fit(np.zeros((1, 4, 2)))
    with pytest.raises(ValueError, match="NaN"):
        PCAMotionModel().fit(np.full((3, 4, 2), np.nan))


@pytest.fixture(scope="module")
def walk_model():
    trials = [data.trial(n).path for n in ("07_01", "07_02", "08_01", "02_01")]
    return learn(trials, "walk")


def test_learn_on_real_walks(walk_model):
    model, report = walk_model
    assert len(report.segments) >= 4
    assert model.n_samples == 32 and model.cyclic
    assert model.pca.q(model.n_components) >= 0.9
    assert set(model.subjects) == {"07", "08", "02"}
    for errs in report.retarget_mm.values():
        assert max(errs) < 15.0  # mm


def test_learned_foot_contact_is_a_gait(walk_model):
    """Cycles start at left heel strike: the left foot is planted in the first part of the
    cycle and swings in the second half, the right foot the other way round; every foot point
    is planted for a good part (but not all) of the cycle."""
    model, _ = walk_model
    mu = np.linspace(0.0, 1.0, 64, endpoint=False)
    p = model.contact_probability(mu)  # l_ankle, l_toe, r_ankle, r_toe
    assert p.shape == (64, 4) and np.all((p >= 0) & (p <= 1))
    early, late = (mu > 0.1) & (mu < 0.35), (mu > 0.6) & (mu < 0.85)
    assert p[early, 0].mean() > 0.7 and p[late, 0].mean() < 0.1
    assert p[late, 2].mean() > 0.7 and p[early, 2].mean() < 0.1
    assert np.all((p.mean(0) > 0.2) & (p.mean(0) < 0.8))
    np.testing.assert_allclose(model.contact_probability(mu + 1.0), p)  # periodic


def test_model_file_round_trip(tmp_path, walk_model):
    model, _ = walk_model
    path = model.save(tmp_path / "walk.npz")
    back = MotionModel.load(path)
    np.testing.assert_array_equal(back.contact, model.contact)
    np.testing.assert_array_equal(back.pca.components_, model.pca.components_)
    assert back.training == model.training and back.activity == "walk"
    np.testing.assert_allclose(
        back.pose([0.3], np.ones(model.n_components)).pose, model.pose([0.3], np.ones(model.n_components)).pose
    )


def test_bad_model_file(tmp_path):
    p = tmp_path / "x.npz"
    p.write_bytes(b"not a zip")
    with pytest.raises(MotionFileError, match="not an eigenmotion model"):
        MotionModel.load(p)


def test_trials_without_cycles_are_reported_and_skipped(tmp_path):
    golf = data.trial("64_02").path
    walks = [data.trial("07_01").path, data.trial("07_02").path]
    with pytest.warns(UserWarning, match="64_02"):
        _, report = learn([golf, *walks], "walk")
    assert [s[0] for s in report.skipped] == [str(golf)]


def test_golf_key_postures_and_acyclic_model():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model, report = learn([data.trial(n).path for n in ("64_02", "64_03", "64_08")], "golf")
    assert not model.cyclic and model.n_samples == 200
    assert len(model.key_phases) == 4 and model.key_phases[0] == 0 and model.key_phases[-1] == 1
    for seg in report.segments:
        assert list(seg.keys) == sorted(seg.keys)


def test_user_key_frames_override_detection():
    path = data.trial("07_01").path
    _, report = learn([path, data.trial("07_02").path], "walk", key_frames={"07_01": [[62, 129, 193], [129, 193, 257]]})
    keys = [seg.keys for seg in report.segments if seg.trial == "07_01"]
    assert keys == [(62, 129, 193), (129, 193, 257)]
    with pytest.raises(ValueError, match="must increase"):
        learn([path, data.trial("07_02").path], "walk", key_frames={"07_01": [[62, 50, 193]]})


def test_native_single_family_model(tmp_path):
    trials = [data.trial(n).path for n in ("07_01", "07_02", "07_09")]
    model, _ = learn(trials, "walk", native=True)
    assert model.skeleton.family == "acclaim" and not model.canonical
    back = MotionModel.load(model.save(tmp_path / "native.npz"))
    assert back.skeleton.names == model.skeleton.names
    np.testing.assert_allclose(back.skeleton.pre_rotations, model.skeleton.pre_rotations)
    motion = back.synthesize(np.zeros(back.n_components), cycles=1)
    assert np.isfinite(motion.positions()).all()
    from eigenmotion.tracking import Tracker

    with pytest.raises(ValueError, match="canonical body model"):
        Tracker(back)


def test_truncated_model_equals_a_model_fitted_with_that_m():
    rng = np.random.default_rng(8)
    x = rng.normal(size=(15, 10, 4))
    full = PCAMotionModel(n_components=2).fit(x)
    assert len(full.eigen_motions_) == 14
    for m in (1, 5, 14):
        a, b = full.truncated(m), PCAMotionModel(n_components=m).fit(x)
        np.testing.assert_allclose(a.components_, b.components_, atol=1e-10)
        np.testing.assert_allclose(a.training_alpha_, b.training_alpha_, atol=1e-10)
        assert a.noise_variance_ == pytest.approx(b.noise_variance_)
    with pytest.raises(ValueError, match="between 1 and 14"):
        full.truncated(15)


def test_a_skeleton_family_that_cannot_be_retargeted_is_reported(tiny_dir):
    with pytest.warns(UserWarning, match="cannot be mapped onto the canonical body model"):
        _, report = learn([tiny_dir / "tiny.bvh", data.trial("07_01").path, data.trial("07_02").path], "walk")
    assert report.skipped[0][0].endswith("tiny.bvh")


def test_exact_offsets_reproduce_the_source_better():
    from eigenmotion.io import load_motion
    from eigenmotion.retarget import retarget

    motion = load_motion(data.trial("06_01").path).without_leading_rest_frame()[::4]
    anatomical, exact = retarget(motion), retarget(motion, exact=True)
    assert exact.mean_error_mm < anatomical.mean_error_mm
    pelvis = [0, 1, 5]  # one rigid part in the file, drawn by its rest pose: both match it closely
    assert exact.error_mm[:, pelvis].mean() < anatomical.error_mm[:, pelvis].mean() < 2.0


def test_mirrored_motion_is_the_reflection_with_sides_traded():
    from eigenmotion.io import load_motion
    from eigenmotion.retarget import CANONICAL_JOINTS, mirror_motion, retarget

    canon = retarget(load_motion(data.trial("07_01").path)[:40]).motion
    mirrored = mirror_motion(canon)
    partner = [
        CANONICAL_JOINTS.index({"l": "r_", "r": "l_"}[n[0]] + n[2:]) if n[:2] in ("l_", "r_") else i
        for i, n in enumerate(CANONICAL_JOINTS)
    ]
    reflected = (canon.positions() * [-1.0, 1.0, 1.0])[:, partner]
    np.testing.assert_allclose(mirrored.positions(), reflected, atol=1e-12)
    twice = mirror_motion(mirrored)
    np.testing.assert_allclose(twice.angles, canon.angles, atol=1e-15)
    np.testing.assert_allclose(twice.skeleton.offsets, canon.skeleton.offsets, atol=1e-15)
    with pytest.raises(ValueError, match="canonical"):
        mirror_motion(load_motion(data.trial("07_01").path))


def test_learning_with_mirrors_doubles_the_cycles(walk_model):
    model, report = walk_model
    trials = [data.trial(n).path for n in ("07_01", "07_02", "08_01", "02_01")]
    mirrored, _ = learn(trials, "walk", mirror=True)
    flags = [t.get("mirrored", False) for t in mirrored.training]
    assert sum(flags) >= 0.8 * len(report.segments) and len(flags) - sum(flags) == len(report.segments)
    # each mirrored cycle keeps its trial's name, so leaving a trial out leaves its mirror out
    assert {t["trial"] for t in mirrored.training} == {t["trial"] for t in model.training}


def test_model_file_with_a_malformed_contact_field(tmp_path, walk_model):
    model, _ = walk_model
    bad = replace(model, contact=model.contact[:, :5])
    path = bad.save(tmp_path / "bad.npz")
    with pytest.raises(MotionFileError, match="contact"):
        MotionModel.load(path)


def test_angles_alone_equal_the_pose_in_chunks():
    """``angles`` (no derivatives, chunk by chunk) is psi itself, for one style or one per frame."""
    from eigenmotion.models import PCAMotionModel

    rng = np.random.default_rng(4)
    pca = PCAMotionModel(n_components=3).fit(rng.normal(size=(6, 9, 5)))
    mu = rng.uniform(-2, 3, 50)
    alpha = rng.normal(size=(50, 3))
    np.testing.assert_allclose(pca.angles(mu, alpha, chunk=7), pca.pose(mu, alpha).pose, rtol=0, atol=1e-13)
    np.testing.assert_allclose(pca.angles(mu, alpha[0], chunk=16), pca.pose(mu, alpha[0]).pose, rtol=0, atol=1e-13)


def test_a_model_is_frozen(walk_model):
    from dataclasses import FrozenInstanceError

    model, _ = walk_model
    with pytest.raises(FrozenInstanceError):
        model.activity = "run"  # type: ignore[misc]
    fewer = model.with_components(1)
    assert fewer.n_components == 1 and model.n_components > 1 and fewer.skeleton is model.skeleton


def test_learning_from_motions_equals_learning_from_their_files(walk_model):
    """The core takes Motions; the file-reading learn above it gives the same model."""
    from eigenmotion import load_motion
    from eigenmotion.models import TrainingSegment, learn_motions

    model, report = walk_model
    motions = [load_motion(data.trial(n).path) for n in ("07_01", "07_02", "08_01", "02_01")]
    again, rep = learn_motions(motions, "walk")
    np.testing.assert_array_equal(again.pca.mean_, model.pca.mean_)
    np.testing.assert_array_equal(again.pca.eigen_motions_, model.pca.eigen_motions_)
    np.testing.assert_array_equal(again.skeleton.offsets, model.skeleton.offsets)
    assert again.training == model.training
    assert all(isinstance(g, TrainingSegment) for g in rep.segments) and len(rep.segments) == len(report.segments)
    with pytest.raises(TypeError, match="Motions"):
        learn_motions([data.trial("07_01").path, *motions], "walk")


def test_models_do_not_read_files():
    """Learning from files is a layer above the models (eigenmotion.pipelines)."""
    import ast
    from pathlib import Path

    from eigenmotion import models, pipelines

    assert not hasattr(models, "learn") and callable(pipelines.learn)
    for path in Path(models.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text())
        imported = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert not any(m == "io" or m.startswith(("io.", "pipelines")) for m in imported), path.name


def test_joint_angle_spikes_are_found_at_any_frame_rate():
    from eigenmotion.models.outliers import find_spike

    t = np.arange(120) / 120.0
    smooth = np.stack([np.sin(2 * np.pi * t), 0.5 * np.cos(2 * np.pi * t)], axis=1)
    assert find_spike(smooth, 120.0, ["a", "b"]) is None
    spiky = smooth.copy()
    spiky[40, 1] += np.radians(45.0)
    why = find_spike(spiky, 120.0, ["a", "b"])
    assert why is not None and "b goes 45 degrees" in why and "frame 40" in why
    assert find_spike(spiky[::12], 10.0, ["a", "b"]) is None  # 10 fps: smooth motion turns far more per frame


def test_a_motion_unlike_the_other_trials_is_a_reconstruction_outlier():
    from eigenmotion.models.outliers import reconstruction_outliers

    rng = np.random.default_rng(1)
    basis = rng.normal(size=(3, 8, 4))
    motions = np.einsum("mk,ksd->msd", rng.normal(size=(24, 3)), basis) + 0.05 * rng.normal(size=(24, 8, 4))
    trials = [f"t{i // 2}" for i in range(24)]  # two motions per trial
    assert reconstruction_outliers(motions, trials) == []
    bad = motions.copy()
    bad[7] += 2.0 * rng.normal(size=(8, 4))  # a pattern no other trial has
    found = reconstruction_outliers(bad, trials)
    assert [i for i, *_ in found] == [7]
    assert found[0][1] > 4.0 * found[0][2]


def test_a_bad_cycle_is_rejected_with_its_reason_or_kept_on_request():
    """CMU 07_12 (a jittery trial) would own an eigen-motion: it is left out and reported."""
    trials = [
        data.trial(n).path for n in ("07_12", "07_01", "07_02", "07_03", "07_04", "07_06", "08_01", "08_02", "02_01")
    ]
    with pytest.warns(UserWarning, match="rejected the cycle of 07_12 frames .*reconstruction outlier"):
        model, report = learn(trials, "walk")
    assert [r.trial for r in report.rejected] == ["07_12"] and not report.rejected[0].kept
    assert "07_12" not in {t["trial"] for t in model.training}
    with pytest.warns(UserWarning, match="kept the cycle of 07_12"):
        kept, again = learn(trials, "walk", keep_outliers=True)
    assert "07_12" in {t["trial"] for t in kept.training} and again.rejected[0].kept
    assert len(again.segments) == len(report.segments) + 1


def test_one_subject_in_two_file_families_gets_the_same_angles():
    """CMU subject 07 walks in ASF/AMC and in the cgspeed Daz BVH family: the rest pose of each
    family is its zero, so the pelvis, trunk and legs carry the same mean angles in both (with
    one fixed template they differed by 30-40 degrees, the pelvis pitched and every child
    compensating)."""
    from eigenmotion.io import load_motion
    from eigenmotion.retarget import retarget

    asf = retarget(load_motion(data.trial("07_01").path).without_leading_rest_frame()[::2]).motion
    daz = retarget(load_motion(data.trial("07_03").path).without_leading_rest_frame()[::2]).motion
    names = asf.skeleton.dof_names
    gap = np.degrees(daz.angles.mean(0) - asf.angles.mean(0))
    for dof in ("spine.vx", "chest.vx", "l_hip.vx", "r_hip.vx", "l_knee.rx", "r_knee.rx"):
        assert abs(gap[names.index(dof)]) < 6.0, dof


def test_the_rest_skeleton_of_a_canonical_motion_is_its_own():
    from eigenmotion.retarget.canonical import canonical_skeleton
    from eigenmotion.retarget.fit import rest_skeleton

    skel = canonical_skeleton()
    lengths = skel.bone_lengths()
    np.testing.assert_allclose(rest_skeleton(skel, lengths).offsets, skel.offsets, atol=1e-12)
    # a T-pose's arms come down, its bends stay: the elbow of the Daz family's rest pose
    from eigenmotion.io import load_motion

    daz = load_motion(data.trial("07_03").path).skeleton
    rest = rest_skeleton(daz, lengths, "cmu-bvh-daz")
    idx = list(rest.names).index
    upper, fore = rest.offsets[idx("l_elbow")], rest.offsets[idx("l_wrist")]
    np.testing.assert_allclose(upper / np.linalg.norm(upper), [0.0, -1.0, 0.0], atol=1e-9)
    bend = np.degrees(np.arccos(np.dot(upper, fore) / np.linalg.norm(upper) / np.linalg.norm(fore)))
    assert 15.0 < bend < 20.0 and fore[2] > 0  # bent forwards by 17 degrees, as in the file


def test_retargeted_angles_stay_on_one_branch():
    """Frames are fitted one by one; near a straight limb a frame could land on another solution
    (an ankle turning 200 degrees and back): the sweep keeps the angles continuous."""
    from eigenmotion.io import load_motion
    from eigenmotion.retarget import retarget

    motion = retarget(load_motion(data.trial("09_01").path).without_leading_rest_frame()).motion
    a = motion.angles
    excursion = np.abs(a[1:-1] - 0.5 * (a[:-2] + a[2:]))
    assert np.degrees(excursion.max()) < 15.0
