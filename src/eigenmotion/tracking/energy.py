"""The window's energy F_t = F_obs + F_g + F_mu + F_alpha (eqs. 8-10) over eq. 7's state.

:class:`WindowEnergy` poses the body once per evaluation (psi, forward kinematics and their
derivatives), hands the :class:`~eigenmotion.kinematics.PosedBody` to every observation term,
and turns the terms' pose derivatives into state derivatives (eqs. 11-13) through the shared
chain rule. When the window's only term offers the compiled kernel's arrays
(:class:`~eigenmotion.tracking.protocol.CompiledWindow`), the observation part runs in one
compiled pass instead (the same residuals and Jacobian; the tests compare the two).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..kinematics import PosedBody, pose_body
from ..models import MotionModel, PoseEval
from ..skeleton import Skeleton
from .fused import projection_window
from .layout import WindowLayout, frame_state_jacobian
from .protocol import CompiledWindow, ObservationTerm, ProjectionArrays


class WindowEnergy:
    """F_t over the frames ``frames`` of ``terms``: ``energy(s, with_jac) -> (r, J)``.

    Parameters
    ----------
    model : the motion model (its m eigen-motions are the style's unknowns)
    skeleton : the body being tracked
    terms : observation terms (:class:`~eigenmotion.tracking.protocol.ObservationTerm`)
    frames : (f,) the window's frames, in the terms' numbering
    prior : (A (rows, n_state), b (rows,)), the priors' rows (see :func:`priors.window_prior`)
    obs_weight_ratio : the observations' weight against the priors (w_type / w_s)
    compiled : use the compiled kernel when the terms allow it
    """

    def __init__(
        self,
        model: MotionModel,
        skeleton: Skeleton,
        terms: Sequence[ObservationTerm],
        frames: NDArray,
        prior: tuple[NDArray, NDArray],
        obs_weight_ratio: float = 1.0,
        compiled: bool = True,
    ):
        self.model = model
        self.skeleton = skeleton
        self.terms = list(terms)
        self.frames = np.asarray(frames)
        self.layout = WindowLayout(model.n_components, len(self.frames))
        self.prior_a, self.prior_b = prior
        self.ratio = float(np.sqrt(obs_weight_ratio))
        arrays = None
        if compiled and len(self.terms) == 1 and isinstance(self.terms[0], CompiledWindow):
            arrays = self.terms[0].projection_arrays(self.frames)
        self._compiled: tuple | None = None if arrays is None else self._kernel_inputs(arrays)

    def _kernel_inputs(self, arrays: ProjectionArrays) -> tuple:
        cam = arrays.camera
        return (
            np.ascontiguousarray(self.model.pca.basis),
            self.model.cyclic,
            *self.skeleton.kernel_arrays(),
            cam.K,
            cam.R_cam_world,
            cam.t_cam_world,
            np.ascontiguousarray(arrays.target),
            np.ascontiguousarray(arrays.sqrt_w * self.ratio),
            np.ascontiguousarray(arrays.joints, dtype=np.int64),
        )

    @property
    def compiled(self) -> bool:
        """Whether the observations run in the compiled kernel."""
        return self._compiled is not None

    def posed(self, s: NDArray, with_jac: bool) -> tuple[PoseEval, PosedBody]:
        """psi at the state's phases and style, and the body posed with it."""
        alpha, mu, g = self.layout.unpack(s)
        pe = self.model.pose(mu, alpha)
        return pe, pose_body(self.skeleton, g[:, :3], g[:, 3:], pe.pose, with_jacobian=with_jac)

    def __call__(self, s: NDArray, with_jac: bool) -> tuple[NDArray, NDArray | None]:
        if self._compiled is not None:
            return self._compiled_call(s, with_jac, self._compiled)
        pe, body = self.posed(s, with_jac)
        res = [self.prior_a @ s - self.prior_b]
        jacs = [self.prior_a]
        for term in self.terms:
            r, jp = term.residuals(self.frames, body)
            res.append(self.ratio * r.reshape(-1))
            if with_jac:
                assert jp is not None
                jacs.append(self.ratio * self.layout.scatter(frame_state_jacobian(jp, pe)))
        return np.concatenate(res), (np.concatenate(jacs) if with_jac else None)

    def _compiled_call(self, s: NDArray, with_jac: bool, inputs: tuple):
        lay = self.layout
        n_prior = len(self.prior_a)
        n_obs = 2 * inputs[-2].size
        r = np.empty(n_prior + n_obs)
        r[:n_prior] = self.prior_a @ s - self.prior_b
        jac = np.empty((n_prior + n_obs, lay.n_state)) if with_jac else np.empty((1, 1))
        projection_window(
            *inputs,
            s,
            lay.m,
            lay.f,
            lay.mu_start,
            lay.g_start,
            with_jac,
            r[n_prior:],  # type: ignore[call-arg]
            jac[n_prior:] if with_jac else jac,
        )
        if not with_jac:
            return r, None
        jac[:n_prior] = self.prior_a
        return r, jac
