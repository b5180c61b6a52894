"""``MotionModel``: a PCA motion model on the canonical skeleton, with its metadata and file format."""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import MotionFileError
from ..motion import Motion
from ..retarget.canonical import CANONICAL_JOINTS, canonical_skeleton
from ..skeleton import Skeleton
from .pca import PCAMotionModel, PoseEval, sample_phases

FORMAT = "eigenmotion-motion-model"
FORMAT_VERSION = 2  # 2: any skeleton stored; 1: canonical skeleton implied


@dataclass(frozen=True)
class MotionModel:
    """A learned motion model (frozen: derive a changed one with :func:`dataclasses.replace`,
    e.g. :meth:`with_components`).

    Attributes
    ----------
    pca : PCAMotionModel
    activity : str
    skeleton : Skeleton
        Canonical skeleton with the training subjects' mean bone offsets.
    training : list of dict
        One entry per training motion: trial, subject, family, key frames.
    key_phases : list of float
        Phases of the key postures the motions were aligned on.
    root_velocity : ndarray (M, S, 4) or None
        Optional per-sample root velocity of each training motion (forward, lateral, up in
        m/s in the heading frame, and heading rate in rad/s).
    durations : ndarray (M,) or None
        Duration of each training motion (cycle or swing), seconds.
    training_motions : ndarray (M, S, D) or None
        The aligned training motions (joint angles, radians) the PCA was fitted to.
    contact : ndarray (M, S, 4) or None
        Per-sample foot contact of each training motion (fraction in [0, 1]) for the points
        :data:`eigenmotion.cycles.CONTACT_POINTS` (left ankle, left toe, right ankle, right toe).
    """

    pca: PCAMotionModel
    activity: str
    skeleton: Skeleton
    training: list[dict] = field(default_factory=list)
    key_phases: list[float] = field(default_factory=list)
    root_velocity: NDArray | None = None
    durations: NDArray | None = None
    training_motions: NDArray | None = None
    contact: NDArray | None = None

    @property
    def canonical(self) -> bool:
        """Whether the model lives on the canonical body model (needed for tracking)."""
        return self.skeleton.names == CANONICAL_JOINTS

    @property
    def cyclic(self) -> bool:
        return self.pca.cyclic

    @property
    def n_components(self) -> int:
        return self.pca.n_components_

    @property
    def n_samples(self) -> int:
        return self.pca.n_samples

    @property
    def subjects(self) -> list[str]:
        return [t["subject"] for t in self.training]

    @property
    def max_components(self) -> int:
        """How many eigen-motions the model holds (its m is the default in use)."""
        return len(self.pca.eigen_motions_)

    def with_components(self, m: int) -> MotionModel:
        """The same model using its first ``m`` eigen-motions."""
        return replace(self, pca=self.pca.truncated(m))

    def pose(self, mu, alpha) -> PoseEval:
        """psi(mu, alpha): joint angles (F, D) with derivatives in alpha and mu."""
        return self.pca.pose(mu, alpha)

    def angles(self, mu, alpha) -> NDArray:
        """psi(mu, alpha) alone, (F, D), in bounded memory for any F (see :meth:`PCAMotionModel.angles`)."""
        return self.pca.angles(mu, alpha)

    def contact_probability(self, mu: NDArray) -> NDArray | None:
        """(F, 4) probability that each foot point is planted at phases ``mu`` (the training
        motions' contact fraction, interpolated linearly; periodic for cyclic models), or None
        when the model holds no contact."""
        if self.contact is None:
            return None
        mean = self.contact.mean(axis=0)  # (S, 4)
        mu = np.atleast_1d(np.asarray(mu, float))
        if self.cyclic:
            x = self.n_samples * np.mod(mu, 1.0)
            i = np.floor(x).astype(int) % self.n_samples
            w = (x - np.floor(x))[:, None]
            return (1 - w) * mean[i] + w * mean[(i + 1) % self.n_samples]
        x = np.clip(mu, 0.0, 1.0) * (self.n_samples - 1)
        i = np.minimum(np.floor(x).astype(int), self.n_samples - 2)
        w = (x - i)[:, None]
        return (1 - w) * mean[i] + w * mean[i + 1]

    def sample_phases(self) -> NDArray:
        return sample_phases(self.n_samples, self.cyclic)

    def mean_duration(self) -> float:
        """Mean duration of a training motion (cycle or swing), seconds."""
        return float(np.mean(self.durations)) if self.durations is not None and len(self.durations) else 1.0

    def synthesize(self, alpha: NDArray, fps: float = 120.0, cycles: int = 1, duration: float | None = None) -> Motion:
        """A playable motion of ``cycles`` repetitions with style ``alpha``.

        The root advances with the model's mean forward speed when root velocities were
        learned, and stays in place otherwise.
        """
        dur = duration or self.mean_duration()
        n = max(2, round(dur * fps * (cycles if self.cyclic else 1)))
        mu = np.arange(n) / (dur * fps)
        if not self.cyclic:
            mu = np.linspace(0.0, 1.0, n)
        angles = self.angles(mu, np.asarray(alpha, float))
        rest = self.skeleton.rest_positions()
        height = -min(rest[:, 1].min(), 0.0) + 0.02
        root = np.zeros((n, 3))
        root[:, 1] = height
        if self.root_velocity is not None:
            speed = float(self.root_velocity[..., 0].mean())
            root[:, 2] = speed * np.arange(n) / fps
        return Motion(self.skeleton, root, np.zeros((n, 3)), angles, fps=fps, source=f"model:{self.activity}")

    # -------------------------------------------------------------- file format
    def save(self, path: str | Path) -> Path:
        """Write one ``.npz`` file (arrays + JSON metadata); written to a temporary name first."""
        p = Path(path)
        if p.suffix != ".npz":
            p = p.with_name(p.name + ".npz")
        meta = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "activity": self.activity,
            "cyclic": self.cyclic,
            "n_samples": self.n_samples,
            "n_components": self.n_components,
            "dof_names": self.skeleton.dof_names,
            "joints": list(self.skeleton.names),
            "joint_axes": list(self.skeleton.joint_axes),
            "convention": self.skeleton.convention,
            "family": self.skeleton.family,
            "training": self.training,
            "key_phases": self.key_phases,
        }
        arrays = {
            "mean": self.pca.mean_,
            "components": self.pca.eigen_motions_,
            "eigenvalues": self.pca.eigenvalues_,
            "training_alpha": self.pca._all_training_alpha,
            "noise_variance": np.array(self.pca.noise_variance_),
            "offsets": self.skeleton.offsets,
            "parents": self.skeleton.parents,
            "pre_rotations": self.skeleton.pre_rotations,
            "limits": self.skeleton.limits,
        }
        if self.root_velocity is not None:
            arrays["root_velocity"] = self.root_velocity
        if self.durations is not None:
            arrays["durations"] = self.durations
        if self.training_motions is not None:
            arrays["training_motions"] = self.training_motions
        if self.contact is not None:
            arrays["contact"] = self.contact
        tmp = p.with_name(p.name + ".tmp.npz")
        np.savez_compressed(tmp, meta=np.array(json.dumps(meta)), **arrays)
        tmp.replace(p)
        return p

    @classmethod
    def load(cls, path: str | Path) -> MotionModel:
        p = Path(path)
        if p.is_dir():
            raise MotionFileError("is a folder, not a model file", p)
        if not p.is_file():
            raise MotionFileError("model file not found", p)
        try:
            with p.open("rb") as fh:
                magic = fh.read(4)
        except OSError as exc:
            raise MotionFileError(f"cannot read model file ({exc.strerror or exc})", p) from exc
        if magic != b"PK\x03\x04":  # every .npz is a zip archive
            raise MotionFileError(
                "not an eigenmotion model file (expected the .npz that 'eigenmotion learn' writes)", p
            )
        try:
            with np.load(p, allow_pickle=False) as z:
                if "meta" not in z.files:
                    raise MotionFileError("not an eigenmotion model file (an .npz without its 'meta' entry)", p)
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k] for k in z.files if k != "meta"}
        except MotionFileError:
            raise
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            raise MotionFileError(f"not a readable eigenmotion model file ({exc})", p) from exc
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            raise MotionFileError("not an eigenmotion model file (no format tag)", p)
        if meta.get("version") not in (1, FORMAT_VERSION):
            raise MotionFileError(f"model format version {meta.get('version')} is not supported", p)
        try:
            return cls._from_file(meta, arrays, p)
        except (KeyError, ValueError, IndexError, TypeError) as exc:
            if isinstance(exc, MotionFileError):
                raise
            raise MotionFileError(f"model file is malformed ({type(exc).__name__}: {exc})", p) from exc

    @classmethod
    def _from_file(cls, meta: dict, arrays: dict, p: Path) -> MotionModel:
        if meta["version"] == 1:
            base = canonical_skeleton()
            arrays.update(parents=base.parents, pre_rotations=base.pre_rotations, limits=base.limits)
            meta.update(joint_axes=list(base.joint_axes), convention=base.convention, family=base.family)
        try:
            skel = Skeleton(
                tuple(meta["joints"]),
                arrays["parents"],
                arrays["offsets"],
                tuple(meta["joint_axes"]),
                arrays["pre_rotations"],
                arrays["limits"],
                meta["convention"],
                meta["family"],
            )
        except (KeyError, ValueError) as exc:
            raise MotionFileError(f"model skeleton is malformed ({exc})", p) from exc
        if skel.n_dofs != arrays["mean"].shape[-1]:
            raise MotionFileError("model skeleton and eigen-motions disagree on the number of joint angles", p)
        contact = arrays.get("contact")
        if contact is not None and (
            contact.ndim != 3 or contact.shape[1:] != (arrays["mean"].shape[0], 4) or not np.all(np.isfinite(contact))
        ):
            raise MotionFileError(
                f"model field 'contact' must be finite, (M, {arrays['mean'].shape[0]}, 4); got shape {contact.shape}", p
            )
        pca = PCAMotionModel.from_arrays(
            arrays["mean"],
            arrays["components"],
            arrays["eigenvalues"],
            meta["cyclic"],
            arrays["training_alpha"],
            int(meta["n_components"]),
        )
        return cls(
            pca=pca,
            activity=meta["activity"],
            skeleton=skel,
            training=meta["training"],
            key_phases=meta["key_phases"],
            root_velocity=arrays.get("root_velocity"),
            durations=arrays.get("durations"),
            training_motions=arrays.get("training_motions"),
            contact=contact,
        )
