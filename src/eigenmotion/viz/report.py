"""The paper's model figures as PNG files (Figs. 1, 2, 6-7) and tracking overlays (Fig. 12)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..models import MotionModel
from ..retarget import CANONICAL_JOINTS


def _plt():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise RuntimeError("plots need matplotlib: pip install 'eigenmotion[viz]'") from exc
    return plt


def _save(plt, fig, path: Path, dpi: int = 110) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def q_curve(models: dict[str, MotionModel], path: Path, m_max: int = 10) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for name, model in models.items():
        q = np.asarray(model.pca.q())[:m_max]
        ax.plot(np.arange(1, len(q) + 1), q, marker="o", label=name)
    ax.axhline(0.9, color="grey", lw=0.8, ls="--")
    ax.set_xlabel("number of eigen-motions m")
    ax.set_ylabel("Q(m)")
    ax.set_ylim(0, 1.02)
    ax.legend()
    return _save(plt, fig, path)


def style_scatter(model: MotionModel, path: Path, dims: tuple[int, int] = (0, 1)) -> Path:
    plt = _plt()
    a = model.pca.training_alpha_
    fig, ax = plt.subplots(figsize=(5, 4))
    labels = [f"{t['subject']} {t.get('activity', '')}".strip() for t in model.training]
    markers = "os^vD<>ph*"
    for k, lab in enumerate(sorted(set(labels))):
        sel = [i for i, x in enumerate(labels) if x == lab]
        ax.scatter(
            a[sel, dims[0]],
            a[sel, dims[1]] if a.shape[1] > dims[1] else 0 * a[sel, 0],
            marker=markers[k % len(markers)],
            label=lab,
        )
    ax.set_xlabel(f"alpha_{dims[0] + 1}")
    ax.set_ylabel(f"alpha_{dims[1] + 1}")
    ax.set_title(f"{model.activity}: training motions, one marker per subject")
    ax.legend(fontsize=7)
    return _save(plt, fig, path)


def eigen_motions(model: MotionModel, path: Path, n: int = 5) -> Path:
    """Upper-leg (hip) and lower-leg (knee) sagittal flexion of the eigen-motions and their mu-derivatives."""
    plt = _plt()
    names = model.skeleton.dof_names
    dofs = {
        "upper leg flexion (l_hip.vx)": names.index("l_hip.vx"),
        "lower leg flexion (l_knee.rx)": names.index("l_knee.rx"),
    }
    mu = np.linspace(0, 1, 200)
    from ..models.pca import spline_weights

    idx, w, dw = spline_weights(mu, model.n_samples, model.cyclic)
    basis = model.pca.components_
    fig, axes = plt.subplots(2, 2, figsize=(9, 6))
    for row, (label, d) in enumerate(dofs.items()):
        for i in range(min(n, model.n_components)):
            samples = basis[i][:, d][idx]
            axes[row, 0].plot(mu, (samples * w).sum(1), label=f"Theta_{i + 1}")
            axes[row, 1].plot(mu, (samples * dw).sum(1))
        axes[row, 0].set_title(label)
        axes[row, 1].set_title("d/dmu of " + label)
        axes[row, 0].set_xlabel("phase mu")
        axes[row, 1].set_xlabel("phase mu")
    axes[0, 0].legend(fontsize=7)
    return _save(plt, fig, path)


def _draw_skeleton(ax, pos, parents, offset_x, color):
    for j, p in enumerate(parents):
        if p >= 0:
            ax.plot([pos[p, 2] + offset_x, pos[j, 2] + offset_x], [pos[p, 1], pos[j, 1]], color=color, lw=1.5)


def far_sample(model: MotionModel, seed: int = 0, far_sd: float = 2.5) -> np.ndarray:
    """A style ``far_sd`` prior standard deviations from the origin, in a seeded random direction."""
    direction = np.random.default_rng(seed).normal(size=model.n_components)
    return direction / np.linalg.norm(direction) * far_sd * np.sqrt(model.pca.eigenvalues_[: model.n_components])


def sample_plane(model: MotionModel, path: Path, seed: int = 0, far_sd: float = 2.5) -> Path:
    """Fig. 6: training motions in (alpha_1, alpha_2), the prior's 1-sd ellipse, the origin sample
    and the far sample drawn in :func:`skeleton_strip`."""
    plt = _plt()
    a = model.pca.training_alpha_
    sd = np.sqrt(model.pca.eigenvalues_[:2])
    far = far_sample(model, seed, far_sd)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.scatter(a[:, 0], a[:, 1] if a.shape[1] > 1 else 0 * a[:, 0], s=12, color="grey", label="training motions")
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(sd[0] * np.cos(t), (sd[1] if len(sd) > 1 else 0) * np.sin(t), "--", color="C0", label="1 sd of the prior")
    ax.scatter([0], [0], marker="*", s=120, color="C0", label="origin (most probable)")
    ax.scatter(
        [far[0]], [far[1] if len(far) > 1 else 0], marker="X", s=90, color="C3", label=f"far sample ({far_sd} sd)"
    )
    ax.set_xlabel("alpha_1")
    ax.set_ylabel("alpha_2")
    ax.set_title(f"{model.activity}: samples of the model")
    ax.legend(fontsize=7)
    return _save(plt, fig, path)


def skeleton_strip(model: MotionModel, path: Path, seed: int = 0, far_sd: float = 2.5, poses: int = 8) -> Path:
    """Mean motion (origin, most probable) and a sample far from it (Figs. 6-7), side view."""
    plt = _plt()
    from ..kinematics import forward

    far = far_sample(model, seed, far_sd)
    fig, axes = plt.subplots(2, 1, figsize=(12, 4.5))
    mu = np.linspace(0, 1, poses, endpoint=not model.cyclic)
    for ax, (title, alpha) in zip(
        axes,
        [("alpha = 0 (mean motion)", np.zeros(model.n_components)), (f"far sample ({far_sd} sd)", far)],
        strict=True,
    ):
        ang = model.pose(mu, alpha).pose
        pos = forward(model.skeleton, np.zeros((len(mu), 3)), np.zeros((len(mu), 3)), ang)
        for k in range(len(mu)):
            _draw_skeleton(ax, pos[k], model.skeleton.parents, k * 1.0, "C0" if alpha is not far else "C3")
        ax.set_aspect("equal")
        ax.set_title(title)
        ax.axis("off")
    return _save(plt, fig, path)


def pose_pca_contrast(model: MotionModel, path: Path) -> Path:
    """Fig. 5: the same training data as single poses, projected on a pose-PCA; subjects mix."""
    plt = _plt()
    x = model.training_motions
    assert x is not None
    poses = x.reshape(-1, x.shape[-1])
    centred = poses - poses.mean(0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    proj = centred @ vt[:4].T
    labels = np.repeat([t["subject"] for t in model.training], x.shape[1])
    fig, axes = plt.subplots(1, 2, figsize=(9, 4))
    for k, subject in enumerate(sorted(set(labels))):
        sel = labels == subject
        for ax, (a, b) in zip(axes, [(0, 1), (2, 3)], strict=True):
            ax.scatter(proj[sel, a], proj[sel, b], s=4, marker="os^vD<>ph*"[k % 10], label=subject)
    for ax, (a, b) in zip(axes, [(0, 1), (2, 3)], strict=True):
        ax.set_xlabel(f"pose PC {a + 1}")
        ax.set_ylabel(f"pose PC {b + 1}")
    axes[0].legend(fontsize=7, title="subject")
    fig.suptitle("pose PCA of the same data: no separation by subject (compare the motion model's alpha)")
    return _save(plt, fig, path)


def model_report(model: MotionModel, out: Path, extra: dict[str, MotionModel] | None = None) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    models = {model.activity: model, **(extra or {})}
    files = [q_curve(models, out / "q_curve.png"), style_scatter(model, out / "style_alpha12.png")]
    if "l_hip.vx" in model.skeleton.dof_names:
        files.append(eigen_motions(model, out / "eigen_motions_legs.png"))
    files.append(skeleton_strip(model, out / "samples_near_far.png"))
    files.append(sample_plane(model, out / "samples_alpha_plane.png"))
    if model.training_motions is not None:
        files.append(pose_pca_contrast(model, out / "pose_pca_contrast.png"))
    return files


OUTSIDE_COLOUR = "#d62728"  # frames flagged outside the motion model: shaded and labelled in this colour


def _draw_overlay(ax, camera, joints3d_t, keypoints_t, parents, image=None, flagged: bool = False) -> None:
    if image is not None:
        ax.imshow(image, extent=(0, camera.width, camera.height, 0))
    if flagged:  # outside the model: a red veil over the frame, a label and a red frame border
        ax.add_patch(_plt().Rectangle((0, 0), camera.width, camera.height, color=OUTSIDE_COLOUR, alpha=0.18, lw=0))
        ax.text(
            0.03 * camera.width,
            0.06 * camera.height,
            "outside model",
            color=OUTSIDE_COLOUR,
            fontsize=8,
            fontweight="bold",
            va="top",
        )
        for side in ax.spines.values():
            side.set_edgecolor(OUTSIDE_COLOUR)
            side.set_linewidth(3)
    uv = camera.project(joints3d_t)
    for j, p in enumerate(parents):
        if p >= 0:
            ax.plot(uv[[p, j], 0], uv[[p, j], 1], color="C0", lw=1.5)
    if keypoints_t is not None:
        ax.scatter(keypoints_t[:, 0], keypoints_t[:, 1], s=6, color="C3")
    ax.set_xlim(0, camera.width)
    ax.set_ylim(camera.height, 0)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def frame_images(folder: Path) -> list[Path]:
    """Image files of a folder of video frames, in name order."""
    files = sorted(p for p in Path(folder).iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    if not files:
        raise ValueError(f"{folder}: holds no .png / .jpg frames")
    return files


def _image_at(images, t: int):
    """Frame ``t`` of ``images``: a sequence of image files or arrays, or a {frame: array} dict."""
    if images is None:
        return None
    if isinstance(images, dict):
        return images.get(t)
    if t >= len(images):
        return None
    image = images[t]
    return _plt().imread(image) if isinstance(image, str | Path) else image


def _flag(flagged, t: int) -> bool:
    return flagged is not None and t < len(flagged) and bool(flagged[t])


def overlay_strip(camera, joints3d, keypoints, parents, path: Path, frames: int = 8, images=None, flagged=None) -> Path:
    """Projected tracked skeleton (lines) over the observed 2D joints (dots), a strip of frames,
    drawn on the video frames when ``images`` are given (Fig. 12): image files or arrays, one
    per tracked frame, or a {frame: array} dict holding at least :func:`strip_frames`.
    ``flagged`` (per-frame booleans, e.g. :attr:`OutsideModel.outside_model`) shades the frames
    outside the model, and a band under the strip shows all flagged frames of the sequence."""
    plt = _plt()
    fig, axes = plt.subplots(1, frames, figsize=(2 * frames, 2.4))
    for ax, t in zip(np.atleast_1d(axes), strip_frames(len(joints3d), frames), strict=True):
        _draw_overlay(
            ax,
            camera,
            joints3d[t],
            None if keypoints is None else keypoints[t],
            parents,
            _image_at(images, t),
            _flag(flagged, t),
        )
        ax.set_title(
            f"frame {t}" + (" (outside model)" if _flag(flagged, t) else ""),
            fontsize=8,
            color=OUTSIDE_COLOUR if _flag(flagged, t) else "black",
        )
    if flagged is not None and np.any(flagged):
        fig.tight_layout(rect=(0, 0.13, 1, 1))  # room for the band, which tight_layout cannot place
        band = fig.add_axes((0.02, 0.07, 0.96, 0.035))
        band.imshow(
            np.asarray(flagged, float)[None],
            aspect="auto",
            cmap="Reds",
            vmin=0.0,
            vmax=1.6,
            extent=(0, len(flagged), 0, 1),
        )
        band.set_yticks([])
        band.tick_params(labelsize=6, pad=1)
        band.set_title(f"outside the model: {100 * float(np.mean(flagged)):.0f} % of the frames", fontsize=7, pad=1)
        fig.savefig(path, dpi=100)
        plt.close(fig)
        return path
    return _save(plt, fig, path, dpi=100)


def strip_frames(n_frames: int, frames: int = 8) -> list[int]:
    """The frames an overlay strip shows."""
    return [int(t) for t in np.linspace(0, n_frames - 1, frames).astype(int)]


def render_overlay(camera, joints3d_t, keypoints_t, parents, image, flagged: bool = False) -> np.ndarray:
    """One frame's overlay at the image's own size, as an RGB uint8 array (shaded when ``flagged``)."""
    plt = _plt()
    h, w = image.shape[:2]
    fig = plt.figure(figsize=(w / 100, h / 100), dpi=100)
    ax = fig.add_axes((0, 0, 1, 1))
    _draw_overlay(ax, camera, joints3d_t, keypoints_t, parents, image, flagged)
    ax.axis("off")
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    plt.close(fig)
    return rgba[:h, :w, :3].copy()


def overlay_frames(camera, joints3d, keypoints, parents, images, out: Path, progress=None, flagged=None) -> list[Path]:
    """One overlay PNG per video frame in ``out`` (the frames a video tool can join); frames
    ``flagged`` outside the model are shaded; ``progress(done, total)`` is told after each frame."""
    plt = _plt()
    out.mkdir(parents=True, exist_ok=True)
    written = []
    total = min(len(images), len(joints3d))
    for t in range(total):
        if progress:
            progress(t, total)
        image = _image_at(images, t)
        rgb = render_overlay(
            camera, joints3d[t], None if keypoints is None else keypoints[t], parents, image, _flag(flagged, t)
        )
        target = out / f"overlay_{t:05d}.png"
        plt.imsave(target, rgb)
        written.append(target)
    if progress:
        progress(total, total)
    return written


def overlay_video(
    camera, joints3d, keypoints, parents, video: Path, out: Path, fps: float, progress=None, flagged=None
) -> tuple[Path, dict]:
    """The overlay drawn on every frame of a video file, encoded as a video at ``out`` (frames
    ``flagged`` outside the model shaded); returns it and the decoded frames an overlay strip
    shows ({frame: array}). ``progress(done, total)`` is told after each frame (total: the
    tracked frames)."""
    from ..io.video import read_video_frames, write_video

    keep = set(strip_frames(len(joints3d)))
    kept: dict[int, np.ndarray] = {}

    def drawn():
        for t, image in enumerate(read_video_frames(video)):
            if t >= len(joints3d):
                break
            if t in keep:
                kept[t] = image
            yield render_overlay(
                camera, joints3d[t], None if keypoints is None else keypoints[t], parents, image, _flag(flagged, t)
            )
            if progress:
                progress(t + 1, len(joints3d))

    return write_video(drawn(), out, fps), kept


__all__ = [
    "CANONICAL_JOINTS",
    "frame_images",
    "model_report",
    "overlay_frames",
    "overlay_strip",
    "overlay_video",
    "render_overlay",
    "strip_frames",
]
