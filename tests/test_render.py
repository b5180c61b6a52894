"""The renderer: the compiled ray caster against its numpy twin, silhouettes against the
ellipsoids' projections, a texture that moves with the body, determinism, and ``eigenmotion
render``'s files."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from scipy.ndimage import binary_erosion

from eigenmotion import load_motion
from eigenmotion.body import BodyVolume, PlacedVolume
from eigenmotion.cameras import Camera
from eigenmotion.cli import main
from eigenmotion.kinematics import pose_body
from eigenmotion.render import (
    CameraRays,
    Renderer,
    RenderOptions,
    body_volume_for,
    cast,
    cast_pixels_reference,
    mocap_scene,
    render_sequence,
)
from eigenmotion.render.raycast import in_camera, silhouette_boxes
from tests.conftest import bundled

SHARP = RenderOptions(noise=0.0, blur=0.0, seed=5)


@pytest.fixture(scope="module")
def scene():
    """Five frames of a bundled walk on the canonical body, seen by the protocol's camera."""
    return mocap_scene(load_motion(bundled("07_01")), start=0, stop=40, every=8)


def _placed(scene, frames=slice(None)):
    m = scene.motion
    body = pose_body(m.skeleton, m.root_position[frames], m.root_rotation[frames], m.angles[frames])
    return body, BodyVolume.from_skeleton(m.skeleton).place(body)


def _cameras(scene):
    """The protocol's camera, the same with lens distortion, with a barrel distortion that folds
    before the image's corners (rays there are NaN: they see nothing), and one close to the
    pelvis whose near parts straddle the camera's plane (unbounded silhouettes)."""
    cam = scene.camera
    distorted = replace(cam, dist=np.array([-0.25, 0.08, 0.002, -0.001, 0.0]))
    pelvis = scene.motion.positions()[0, 0]
    close = Camera.look_at(pelvis + [0.0, 0.1, 0.3], pelvis, 300.0, 160, 120)
    folded = replace(cam, dist=np.array([-0.6, 0.0, 0.0, 0.0, 0.0]))
    return {"pinhole": cam, "distorted": distorted, "folded": folded, "close": close}


@pytest.mark.parametrize("which", ["pinhole", "distorted", "folded", "close"])
def test_the_compiled_ray_caster_equals_its_numpy_twin(scene, which):
    cam = _cameras(scene)[which]
    _, placed = _placed(scene)
    rays = CameraRays.of(cam)
    assert np.isnan(rays.xy).any() == (which == "folded")
    hits = cast(placed, rays)
    rng = np.random.default_rng(3)
    ys, xs = np.nonzero(hits.masks.any(axis=0))
    # random pixels over the image and over the body's region (so that most rays hit)
    pixels = np.concatenate(
        [
            np.column_stack([rng.integers(0, cam.width, 1500), rng.integers(0, cam.height, 1500)]),
            np.column_stack([xs, ys])[rng.integers(0, len(xs), 2500)],
        ]
    )
    ref = cast_pixels_reference(placed, rays, pixels)
    got_labels = hits.labels[:, pixels[:, 1], pixels[:, 0]]
    np.testing.assert_array_equal(got_labels, ref.labels)
    hit = ref.labels >= 0
    assert hit.mean() > 0.15 and (~hit).mean() > 0.1
    np.testing.assert_allclose(hits.depth[:, pixels[:, 1], pixels[:, 0]][hit], ref.depth[hit], rtol=1e-6)
    np.testing.assert_allclose(hits.local[:, pixels[:, 1], pixels[:, 0]][hit], ref.local[hit], atol=1e-6)
    assert np.all(np.isinf(hits.depth[:, pixels[:, 1], pixels[:, 0]][~hit]))


def test_silhouette_boxes_are_tight_bounds_of_each_ellipsoid(scene):
    _, placed = _placed(scene)
    cam = scene.camera
    centres, axes = in_camera(placed, cam)
    radii = placed.volume.radii
    boxes = silhouette_boxes(centres, axes, radii)
    rng = np.random.default_rng(0)
    sphere = rng.normal(size=(20000, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    surface = centres[:, :, None] + np.einsum("fkab,kb,nb->fkna", axes, radii, sphere)  # (F, K, n, 3)
    xy = surface[..., :2] / surface[..., 2:]
    lo, hi = xy.min(axis=2), xy.max(axis=2)
    assert np.all(boxes[..., 0] <= lo[..., 0]) and np.all(boxes[..., 1] >= hi[..., 0])
    assert np.all(boxes[..., 2] <= lo[..., 1]) and np.all(boxes[..., 3] >= hi[..., 1])
    width = boxes[..., 1] - boxes[..., 0]
    # 20000 surface samples come within a few per cent of the box's edges
    np.testing.assert_allclose(lo[..., 0], boxes[..., 0], atol=0.03 * width.max())
    np.testing.assert_allclose(hi[..., 1], boxes[..., 3], atol=0.03 * width.max())


def _grown(mask: np.ndarray, pixels: int) -> np.ndarray:
    """``mask`` grown by ``pixels`` in every direction (diagonals included)."""
    return ~binary_erosion(~mask, structure=np.ones((3, 3), bool), iterations=pixels, border_value=1)


def test_the_mask_is_the_projection_of_the_ellipsoids(scene):
    body, placed = _placed(scene, slice(0, 2))
    cam = scene.camera
    out = Renderer(cam, body_volume_for(scene.motion), SHARP).render(body)
    # every pixel of a coarse grid whose ray meets an ellipsoid (numpy, every ray against every part) is in the mask
    jj, ii = np.mgrid[0 : cam.height : 3, 0 : cam.width : 3]
    pixels = np.column_stack([ii.ravel(), jj.ravel()])
    ref = cast_pixels_reference(placed, CameraRays.of(cam), pixels)
    np.testing.assert_array_equal(out.masks[:, pixels[:, 1], pixels[:, 0]], ref.labels >= 0)
    # and, without rays: every surface point's pixel is in the mask (one pixel of slack), and the
    # mask holds nothing farther than a pixel from a projected surface point
    rng = np.random.default_rng(1)
    sphere = rng.normal(size=(60000, 3))
    sphere /= np.linalg.norm(sphere, axis=1, keepdims=True)
    radii = placed.volume.radii
    for f in range(2):
        surface = placed.centres[f, :, None] + np.einsum("kab,kb,nb->kna", placed.axes[f], radii, sphere)
        uv = np.round(cam.project(surface.reshape(-1, 3))).astype(int)
        uv = uv[(uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)]
        painted = np.zeros((cam.height, cam.width), bool)
        painted[uv[:, 1], uv[:, 0]] = True
        assert np.all(_grown(out.masks[f], 1)[painted])
        assert np.all(_grown(painted, 2)[binary_erosion(out.masks[f], iterations=1)])
    assert np.all(np.isfinite(out.depth[out.masks])) and np.all(np.isinf(out.depth[~out.masks]))
    assert np.all(out.depth[out.masks] > 0) and np.all((out.labels >= 0) == out.masks)
    np.testing.assert_allclose(out.joints2d, cam.project(body.positions))


def _shift_of(a: np.ndarray, b: np.ndarray, region: np.ndarray, search: int = 6) -> tuple[np.ndarray, float, float]:
    """The integer image shift (dx, dy) taking ``a``'s pixels in ``region`` onto ``b`` with the
    highest normalised cross-correlation; the best and the zero shift's correlation."""
    ys, xs = np.nonzero(region)
    pa = a[ys, xs] - a[ys, xs].mean()
    best, best_shift, zero = -2.0, np.zeros(2, int), 0.0
    for dy in range(-search, search + 1):
        for dx in range(-search, search + 1):
            pb = b[ys + dy, xs + dx]
            pb = pb - pb.mean()
            ncc = float((pa * pb).sum() / np.sqrt((pa**2).sum() * (pb**2).sum()))
            if dx == dy == 0:
                zero = ncc
            if ncc > best:
                best, best_shift = ncc, np.array([dx, dy])
    return best_shift, best, zero


def test_the_texture_moves_with_the_body(scene):
    """A root translation parallel to the image moves the body's pixels, texture and all: the
    inside of the body (its outline left out) correlates best at the projected shift."""
    m = scene.motion
    cam = scene.camera
    root = m.root_position[2]
    target = cam.project(root) + [4.0, -2.0]  # 4 px right, 2 px up, at the root's depth
    z = cam.to_camera(root)[2]
    moved_cam = np.concatenate([cam.undistort(target), [1.0]]) * z
    moved = cam.R_cam_world.T @ (moved_cam - cam.t_cam_world)
    body = pose_body(m.skeleton, np.stack([root, moved]), m.root_rotation[[2, 2]], m.angles[[2, 2]])
    out = Renderer(cam, body_volume_for(m), replace(SHARP, noise=1.0)).render(body)
    grey = out.images.astype(float).mean(axis=-1)
    inner = binary_erosion(out.masks[0], iterations=3)
    assert inner.sum() > 1500
    shift, best, zero = _shift_of(grey[0], grey[1], inner)
    np.testing.assert_array_equal(shift, [4, -2])
    assert best > 0.9 and zero < best - 0.3  # the texture, not the plain colours, finds the shift
    # the parts keep their labels under the shift (but where depth makes a boundary shift a little less or more)
    assert np.mean(out.labels[1][np.roll(inner, (-2, 4), axis=(0, 1))] == out.labels[0][inner]) > 0.99


def test_rendering_is_deterministic_and_the_same_whatever_the_chunks(scene):
    opts = RenderOptions(noise=3.0, blur=0.8, seed=11)
    a = render_sequence(scene.motion, scene.camera, options=opts)
    b = render_sequence(scene.motion, scene.camera, options=opts)
    np.testing.assert_array_equal(a.images, b.images)
    renderer = Renderer(scene.camera, body_volume_for(scene.motion), opts)
    ones = [c.images for c in renderer.frames(scene.motion, chunk=1)]
    np.testing.assert_array_equal(np.concatenate(ones), a.images)
    other = render_sequence(scene.motion, scene.camera, options=replace(opts, seed=12))
    assert np.mean(other.images != a.images) > 0.5
    np.testing.assert_array_equal(other.masks, a.masks)  # the seed changes the look, not the geometry
    assert np.mean(a.images[0] != a.images[1]) > 0.5  # each frame has its own noise


def test_the_background_is_the_same_behind_every_frame(scene):
    clean = render_sequence(scene.motion, scene.camera, options=SHARP)
    renderer = Renderer(scene.camera, body_volume_for(scene.motion), SHARP)
    plate = renderer.background_image
    for f in range(len(clean)):
        np.testing.assert_array_equal(clean.images[f][~clean.masks[f]], plate[~clean.masks[f]])
    noisy = render_sequence(scene.motion, scene.camera, options=replace(SHARP, noise=4.0))
    diff = noisy.images.astype(float) - plate
    off = ~noisy.masks
    assert abs(diff[off].mean()) < 0.2 and 3.5 < diff[off].std() < 4.5
    # background subtraction finds the body
    found = np.abs(diff).max(axis=-1) > 20
    inter = (found & noisy.masks).sum()
    assert inter / (found | noisy.masks).sum() > 0.85
    assert len(np.unique(clean.labels)) == body_volume_for(scene.motion).n_parts + 1  # every part seen


def test_options_and_volumes_are_checked(scene):
    with pytest.raises(ValueError, match="noise"):
        RenderOptions(noise=-1)
    with pytest.raises(ValueError, match="blur"):
        RenderOptions(blur=float("nan"))
    with pytest.raises(ValueError, match="seed"):
        RenderOptions(seed=-3)
    raw = load_motion(bundled("07_01"))
    with pytest.raises(ValueError, match="retarget it first"):
        body_volume_for(raw)

    with pytest.raises(ValueError, match="out of range"):
        mocap_scene(raw, start=10, stop=10**6)
    away = Camera.look_at(
        scene.camera.center_world, 2 * scene.camera.center_world - scene.motion.positions()[0, 0], 600
    )
    with pytest.raises(ValueError, match="behind the camera"):
        mocap_scene(raw, away, start=0, stop=16, every=8)


def test_an_unposed_camera_is_placed_as_the_protocol_places_its_own(scene):
    raw = load_motion(bundled("07_01"))
    k = np.array([[450.0, 0, 200], [0, 450.0, 150], [0, 0, 1]])
    intrinsics = Camera(k, np.eye(3), np.zeros(3), 400, 300, posed=False)
    placed = mocap_scene(raw, intrinsics, start=0, stop=40, every=8)
    assert placed.camera_placed and placed.camera.posed
    np.testing.assert_array_equal(placed.camera.K, k)
    uv = placed.camera.project(placed.motion.positions())
    assert uv[..., 0].min() > 0 and uv[..., 0].max() < 400 and uv[..., 1].min() > 0 and uv[..., 1].max() < 300


def test_placed_volume_subsets_render_like_the_whole(scene):
    """Frames rendered one at a time equal the batch (the kernel keeps no state across frames)."""
    _, placed = _placed(scene)
    rays = CameraRays.of(scene.camera)
    whole = cast(placed, rays)
    one = cast(PlacedVolume(placed.volume, placed.centres[3:4], placed.axes[3:4]), rays)
    np.testing.assert_array_equal(one.labels[0], whole.labels[3])
    np.testing.assert_array_equal(one.depth[0], whole.depth[3])


def test_the_renderer_sits_below_the_tracker():
    """Image cues in ``tracking`` can use the ray caster: ``render`` imports no tracking,
    evaluation, readers or command line at import time."""
    import subprocess
    import sys

    above = tuple(f"eigenmotion.{p}" for p in ("tracking", "evaluation", "cli", "viz"))
    code = f"import sys, eigenmotion.render; print(sorted(m for m in sys.modules if m.startswith({above!r})))"
    found = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert found.strip() == "[]"


# ------------------------------------------------------------------------------ the command


def test_render_writes_what_it_says(tmp_path, capsys):
    from eigenmotion.io import read_camera
    from eigenmotion.io.images import read_png

    out = tmp_path / "r" / "walk"
    video = tmp_path / "r" / "walk.mp4"
    code = main(
        [
            "render",
            str(bundled("07_01")),
            "-o",
            str(out),
            "--frames",
            "8:40",
            "--every",
            "8",
            "--noise",
            "0",
            "--seed",
            "4",
            "--depth",
            "--video",
            str(video),
            "--fps",
            "12",
        ]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "virtual 640x480 camera" in captured.err  # no --camera: said so
    for name in ("background.png", "truth.npz", "camera.json"):
        assert (out / name).is_file() and f"wrote {out / name}" in captured.out
    assert f"wrote {video}" in captured.out
    frames = sorted((out / "frames").iterdir())
    masks = sorted((out / "masks").iterdir())
    assert [f.name for f in frames] == [f"{t:06d}.png" for t in range(4)] == [f.name for f in masks]
    assert not [p for p in tmp_path.rglob("*") if p.name.startswith(".")]  # no staging, no scratch
    truth = np.load(out / "truth.npz")
    np.testing.assert_array_equal(truth["frames"], [8, 16, 24, 32])
    assert truth["joints3d"].shape == (4, 19, 3) and truth["joints2d"].shape == (4, 19, 2)
    assert truth["depth"].shape == (4, 480, 640) and truth["depth"].dtype == np.float32
    assert float(truth["fps"]) == 120 / 8
    cam = read_camera(out / "camera.json")
    np.testing.assert_allclose(cam.project(truth["joints3d"]), truth["joints2d"], atol=1e-6)
    assert json.loads(str(truth["camera"]))["K"] == cam.K.tolist()
    # the files are exactly what the library renders
    motion = load_motion(bundled("07_01"))
    scene = mocap_scene(motion, start=8, stop=40, every=8)
    direct = render_sequence(scene.motion, scene.camera, options=RenderOptions(noise=0.0, seed=4))
    np.testing.assert_array_equal(read_png(frames[2]), direct.images[2])
    np.testing.assert_array_equal(read_png(masks[2]) > 0, direct.masks[2])
    np.testing.assert_array_equal(truth["labels"], direct.labels)
    bg = read_png(out / "background.png")
    np.testing.assert_array_equal(bg[~direct.masks[0]], direct.images[0][~direct.masks[0]])
    from eigenmotion.io.video import video_info

    info = video_info(video)
    assert (info["width"], info["height"], info["frames"], info["fps"]) == (640, 480, 4, 12)


def test_render_leaves_nothing_when_it_fails(tmp_path, capsys, monkeypatch):
    import eigenmotion.io.images as images

    out = tmp_path / "out"
    out.mkdir()
    (out / "frames").mkdir()
    (out / "frames" / "000000.png").write_text("previous\n")
    real = images.write_png
    calls = [0]

    def failing(*a, **k):
        calls[0] += 1
        if calls[0] > 3:
            raise OSError(28, "No space left on device")
        return real(*a, **k)

    monkeypatch.setattr(images, "write_png", failing)
    code = main(["render", str(bundled("07_01")), "-o", str(out), "--frames", "0:40", "--every", "8"])
    err = capsys.readouterr().err
    assert code == 2 and "No space left on device" in err.splitlines()[-1]
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == ["frames", "frames/000000.png"]
    assert (out / "frames" / "000000.png").read_text() == "previous\n"
