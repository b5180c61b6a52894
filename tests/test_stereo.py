"""Point clouds on the implicit-surface body (eqs. 14-19): the field, its derivatives, outliers,
and tracking a walk from clouds alone."""

from __future__ import annotations

import numpy as np
import pytest

from eigenmotion.body import BodyVolume
from eigenmotion.kinematics import pose_body
from eigenmotion.tracking import RefineOptions, Tracker, TrackerOptions, refine
from eigenmotion.tracking.terms import ImplicitSurfaceTerm, PointClouds
from tests.test_silhouette import _walk
from tests.test_tracking import toy_model


def skin_points(volume: BodyVolume, body, n: int, rng) -> tuple[np.ndarray, np.ndarray]:
    """n points per frame on the ellipsoids' surfaces (uniform over parts and directions) and
    the part each lies on."""
    placed = volume.place(body)
    f = body.positions.shape[0]
    parts = rng.integers(0, volume.n_parts, size=(f, n))
    sphere = rng.normal(size=(f, n, 3))
    sphere /= np.linalg.norm(sphere, axis=-1, keepdims=True)
    x, _ = placed.points_at(parts, sphere)
    return x, parts


def _clouds(model, g, angles, n=300, noise=0.0, outliers=0.0, seed=0):
    skel = model.skeleton
    vol = BodyVolume.from_skeleton(skel)
    rng = np.random.default_rng(seed)
    x, _ = skin_points(vol, pose_body(skel, g[:, :3], g[:, 3:], angles), n, rng)
    x = x + rng.normal(scale=noise, size=x.shape)
    k = int(outliers * n)
    if k:  # uniform in a box about the person
        x[:, :k] = g[:, None, :3] + rng.uniform(-1.5, 1.5, size=(len(g), k, 3))
    return vol, x


@pytest.mark.parametrize("residual", ["field", "distance"])
def test_points_on_the_skin_have_no_residual_and_far_points_are_ignored(residual):
    model = toy_model()
    _, g, angles = _walk(model, n=2)
    vol, x = _clouds(model, g, angles, n=200)
    far = g[:, None, :3] + np.array([[3.0, 0.0, 0.0], [0.0, 2.5, 0.0]])  # metres from the body
    pts = np.concatenate([x, far, np.full((2, 1, 3), np.nan)], axis=1)
    term = ImplicitSurfaceTerm(PointClouds(pts), vol, residual=residual)
    body = pose_body(model.skeleton, g[:, :3], g[:, 3:], angles, with_jacobian=True)
    r, jac = term.residuals(np.arange(2), body)
    assert r.shape == (2, 203) and jac is not None
    np.testing.assert_allclose(r[:, :200], 0.0, atol=1e-9)  # f^b = C exactly on a part's surface
    assert np.all(r[:, 200:] == 0) and np.all(jac[:, 200:] == 0)  # outliers, and a missing point
    assert term.observed(np.arange(2))[:, :202].all() and not term.observed(np.arange(2))[:, 202].any()
    # off the pose, a point outside its part is pulled in (negative), one inside pushed out
    moved = pose_body(model.skeleton, g[:, :3] + [0.0, 0.0, 0.03], g[:, 3:], angles)
    r2, _ = term.residuals(np.arange(2), moved)
    assert (r2[:, :200] < 0).mean() > 0.1 and (r2[:, :200] > 0).mean() > 0.1


@pytest.mark.parametrize("residual", ["field", "distance"])
def test_stereo_residuals_match_finite_differences(residual):
    model = toy_model()
    skel = model.skeleton
    _, g, angles = _walk(model, n=3)
    vol, x = _clouds(model, g, angles, n=150, noise=0.01, outliers=0.1, seed=3)
    term = ImplicitSurfaceTerm(PointClouds(x), vol, residual=residual)
    xs = np.concatenate([g + [0.02, -0.01, 0.03, 0.05, 0.02, -0.03], angles + 0.04], axis=1)

    def res(s):
        body = pose_body(skel, s[:, :3], s[:, 3:6], s[:, 6:], with_jacobian=True)
        return term.residuals(np.arange(3), body)

    r, jac = res(xs)
    assert jac is not None and np.abs(r).max() > 0.5
    eps = 1e-6
    for k in range(xs.shape[1]):
        xp, xm = xs.copy(), xs.copy()
        xp[:, k] += eps
        xm[:, k] -= eps
        num = (res(xp)[0] - res(xm)[0]) / (2 * eps)
        # a point may change part (eq. 17) or cross the outlier level within eps: compare elsewhere
        smooth = np.abs(num - jac[..., k]) < 1e-4 * (1 + np.abs(num))
        assert smooth.mean() > 0.98, k


def test_the_body_offsets_columns_are_differentiated_too():
    model = toy_model()
    skel = model.skeleton
    _, g, angles = _walk(model, n=2)
    vol, x = _clouds(model, g, angles, n=120, noise=0.01, seed=5)
    term = ImplicitSurfaceTerm(PointClouds(x), vol)
    body = pose_body(skel, g[:, :3], g[:, 3:], angles, with_jacobian=True, with_offsets=True)
    r, jac = term.residuals(np.arange(2), body)
    n_pose = 6 + skel.n_dofs
    assert jac is not None and jac.shape[-1] == n_pose + 3 * (skel.n_joints - 1)
    k = n_pose + 3 * (skel.index("l_knee") - 1) + 1  # the thigh's length moves the thigh's centre
    offsets = skel.offsets.copy()
    eps = 1e-6
    offsets[skel.index("l_knee"), 1] += eps
    longer = skel.replace(offsets=offsets)
    rp, _ = term.residuals(np.arange(2), pose_body(longer, g[:, :3], g[:, 3:], angles))
    np.testing.assert_allclose((rp - r) / eps, jac[..., k], rtol=1e-3, atol=1e-3)


def test_a_walk_is_tracked_from_noisy_clouds_with_outliers_alone():
    model = toy_model()
    skel = model.skeleton
    n = 20
    _, g, angles = _walk(model, n=n)
    truth = pose_body(skel, g[:, :3], g[:, 3:], angles).positions
    vol, x = _clouds(model, g, angles, n=400, noise=0.01, outliers=0.15, seed=1)
    term = ImplicitSurfaceTerm(PointClouds(x), vol)
    guess = term.locate(skel, 0)
    assert guess is not None and np.linalg.norm(guess - g[0, :3]) < 0.3
    tracker = Tracker(model, options=TrackerOptions(components=None))
    online = tracker.track([term], n, 30.0)
    refined = refine(tracker, [term], online, RefineOptions())
    err = [np.linalg.norm(r.joints3d - truth, axis=-1).mean() for r in (online, refined)]
    assert err[0] < 0.05 and err[1] < 0.04, err


@pytest.mark.parametrize("residual", ["field", "distance"])
def test_the_compiled_stereo_pass_equals_its_reference(residual):
    model = toy_model()
    skel = model.skeleton
    _, g, angles = _walk(model, n=3)
    vol, x = _clouds(model, g, angles, n=250, noise=0.015, outliers=0.2, seed=7)
    x[1, :5] = np.nan
    term = ImplicitSurfaceTerm(PointClouds(x), vol, residual=residual)
    for with_offsets in (False, True):
        body = pose_body(skel, g[:, :3] + 0.02, g[:, 3:], angles - 0.03, with_jacobian=True, with_offsets=with_offsets)
        r, jac = term.residuals(np.arange(3), body)
        r_ref, jac_ref = term.reference_residuals(np.arange(3), body)
        np.testing.assert_allclose(r, r_ref, atol=1e-10)
        np.testing.assert_allclose(jac, jac_ref, atol=1e-8)
    r_only, none = term.residuals(np.arange(3), pose_body(skel, g[:, :3], g[:, 3:], angles))
    assert none is None and r_only.shape == r.shape


def _write_ply(path, pts, fmt="ascii", extra=True):
    """A PLY with a leading face-free element layout: vertex x y z (+ a colour when ``extra``)."""
    props = ["property float x", "property float y", "property float z"] + (["property uchar red"] if extra else [])
    head = ["ply", f"format {fmt} 1.0", "comment test", f"element vertex {len(pts)}", *props, "end_header"]
    if fmt == "ascii":
        rows = [" ".join(f"{v:.6f}" for v in p) + (" 200" if extra else "") for p in pts]
        path.write_text("\n".join(head + rows) + "\n")
        return
    order = "<" if fmt == "binary_little_endian" else ">"
    fields = [("x", order + "f4"), ("y", order + "f4"), ("z", order + "f4")] + ([("red", "u1")] if extra else [])
    rec = np.zeros(len(pts), dtype=fields)
    for k, c in enumerate("xyz"):
        rec[c] = pts[:, k]
    path.write_bytes(("\n".join(head) + "\n").encode() + rec.tobytes())


def test_point_clouds_are_read_from_npy_and_ply_files_in_frame_order(tmp_path):
    from eigenmotion.errors import MotionFileError
    from eigenmotion.io import read_point_cloud, read_point_clouds

    rng = np.random.default_rng(0)
    clouds = [rng.normal(size=(n, 3)).astype(np.float32).astype(float) for n in (5, 7, 6, 4)]
    np.save(tmp_path / "frame_2.npy", clouds[1])
    np.save(tmp_path / "frame_10.npy", clouds[3])  # after frame_2: numbers sort as numbers
    _write_ply(tmp_path / "frame_1.ply", clouds[0])
    _write_ply(tmp_path / "frame_3.ply", clouds[2], "binary_little_endian")
    got = read_point_clouds(tmp_path)
    assert [len(c) for c in got] == [5, 7, 6, 4]
    for a, b in zip(got, clouds, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-6)
    _write_ply(tmp_path / "big.ply", clouds[0], "binary_big_endian", extra=False)
    np.testing.assert_allclose(read_point_cloud(tmp_path / "big.ply"), clouds[0], atol=1e-6)
    padded = PointClouds.from_frames(got, max_points=6)
    assert padded.points.shape == (4, 6, 3) and padded.valid().sum(1).tolist() == [5, 6, 6, 4]
    # bad files name themselves (and the line, where there is one)
    (tmp_path / "bad").mkdir()
    bad = tmp_path / "bad" / "b.ply"
    bad.write_text(
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n1 two 3\n"
    )
    with pytest.raises(MotionFileError, match=r"b\.ply:9: vertex 1"):
        read_point_cloud(bad)
    np.save(tmp_path / "bad" / "flat.npy", np.zeros((4, 2)))
    with pytest.raises(MotionFileError, match=r"flat\.npy: a point cloud must be .* shape \(n, 3\)"):
        read_point_cloud(tmp_path / "bad" / "flat.npy")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(MotionFileError, match="no point cloud files"):
        read_point_clouds(empty)
