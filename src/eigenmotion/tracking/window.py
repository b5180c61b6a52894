"""The sliding-window tracker (section 4): style, per-frame phase and global pose by LM.

At time t the unknowns are S_t = [alpha, mu_t..mu_{t+f-1}, g_t..g_{t+f-1}] (eq. 7) and the
energy is F_t = F_obs + F_g + F_mu + F_alpha (eqs. 9-10); the estimates of t-1 and t-2 are
held fixed in the second-difference priors. Phase is kept unwrapped (a real number that
grows by one per cycle) and read mod 1 by cyclic models, so the mu prior needs no special
case at the wrap. After solving, frame t's estimate is committed and the window slides.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ..kinematics import forward, forward_with_jacobian
from ..models import MotionModel
from ..motion import Motion
from ..skeleton import Skeleton
from . import cues
from .fused import projection_window
from .lm import LMOptions, levenberg_marquardt
from .terms import JointProjectionTerm


def joint_positions(skel: Skeleton, g: NDArray, angles: NDArray, chunk: int = 4096) -> NDArray:
    """World joints (T, J, 3) of root poses g (T, 6) and angles (T, D), ``chunk`` frames at a
    time: a long sequence needs no (T, J, 3, 3) joint frames at once."""
    out = np.empty((len(g), skel.n_joints, 3))
    for start in range(0, len(g), chunk):
        part = slice(start, start + chunk)
        out[part] = forward(skel, g[part, :3], g[part, 3:], angles[part])
    return out


@dataclass(frozen=True)
class TrackerOptions:
    """Window size, iteration count and the prior weights of eq. 10, as standard deviations.

    The smoothness priors are stated in physical units so that they mean the same at any
    frame rate: ``sigma_*_accel`` are the expected accelerations of the root position (m/s^2),
    root angles (rad/s^2) and phase (1/s^2) — a second difference over frames of length dt is
    ``accel * dt^2`` — and ``sigma_alpha_rate`` is the random-walk rate of the style (per
    sqrt(s)), so that its change between consecutive windows has sd ``rate * sqrt(dt)``.
    ``components`` is how many of the model's eigen-motions the tracker uses (None: the model's
    m, chosen by Q(m) >= 0.9); more than m fit held-out styles better, with the PPCA prior
    keeping the extra coefficients small. The weights are the inverse variances. ``style_prior`` adds the PPCA prior on alpha (in
    units of its standard deviations). ``cadence_prior`` (cyclic models) pulls the phase rate
    towards the training cycles' mean rate, in units of their spread (floored at 20 %); it
    keeps the first windows, which have no history yet, from settling on a half- or
    double-speed phase. ``obs_weight_ratio`` scales the observation weights against all priors
    (the paper's w_type / w_s). ``max_rate`` (Hz; None: every frame) is the highest frame
    rate the window runs at: faster sequences are tracked on every k-th frame,
    k = floor(fps / max_rate), and the result interpolated to every frame (the whole-sequence
    refinement then fits every frame). The settings were chosen at 30 frames/s, and a
    three-frame window at 120 frames/s spans only 1/40 s of motion.
    """

    window: int = 3
    iterations: int = 10
    components: int | None = 24
    sigma_root_accel: float = 72.0
    sigma_rot_accel: float = 144.0
    sigma_mu_accel: float = 4.0
    sigma_alpha_rate: float = 0.5
    style_prior: float = 1.0
    cadence_prior: float = 5.0
    obs_weight_ratio: float = 1.0
    divergence_factor: float = 20.0
    research_s: float = 0.25
    init_phases: int = 12
    init_headings: int = 8
    max_style_sd: float = 6.0
    max_rate: float | None = 30.0


@dataclass
class TrackResult:
    """What the tracker found, frame by frame.

    Attributes
    ----------
    alpha : (T, m) style per frame; mu : (T,) unwrapped phase; g : (T, 6) root pose;
    angles : (T, D); joints3d : (T, J, 3); cost : (T,) final window cost when the frame was
    committed; iterations : (T,); reinitialised : frames where a diverged window was restarted.
    """

    alpha: NDArray
    mu: NDArray
    g: NDArray
    angles: NDArray
    joints3d: NDArray
    cost: NDArray
    iterations: NDArray
    skeleton: Skeleton
    fps: float
    reinitialised: list[int] = field(default_factory=list)

    def motion(self) -> Motion:
        return Motion(self.skeleton, self.g[:, :3], self.g[:, 3:], self.angles, fps=self.fps, source="tracked")


INIT_COMPONENTS = 5  # eigen-motions used by the start search (it starts from the mean style)


class Tracker:
    """Sliding-window LM tracker of a :class:`MotionModel` against composable terms."""

    def __init__(
        self, model: MotionModel, skeleton: Skeleton | None = None, options: TrackerOptions = TrackerOptions()
    ):
        if options.components is not None and model.canonical:
            model = model.with_components(min(options.components, model.max_components))
        self.model = model
        self.skel = skeleton or model.skeleton
        if not model.canonical:
            raise ValueError(
                f"tracking needs a model on the canonical body model; this one was learned on native "
                f"{model.skeleton.family} joint angles (learn it without --native)"
            )
        if self.skel.n_dofs != model.pca.n_dofs:
            raise ValueError("skeleton and model have different joint-angle counts")
        self.opt = options
        self.m = model.n_components
        lam = model.pca.eigenvalues_[: self.m]
        self._sd_alpha = np.sqrt(lam)

    def with_skeleton(self, skeleton: Skeleton) -> Tracker:
        """The same tracker (model, options) for a body with other rest offsets."""
        if skeleton is self.skel:
            return self
        if skeleton.n_dofs != self.skel.n_dofs:
            raise ValueError("skeleton and model have different joint-angle counts")
        other = copy.copy(self)
        other.skel = skeleton
        return other

    # ---------------------------------------------------------------- pieces
    def _pose(self, mu: NDArray, alpha: NDArray, g: NDArray, with_jac: bool):
        pe = self.model.pose(mu, alpha)
        if with_jac:
            pos, jac = forward_with_jacobian(self.skel, g[:, :3], g[:, 3:], pe.pose)
            return pe, pos, jac
        return pe, forward(self.skel, g[:, :3], g[:, 3:], pe.pose), None

    def frame_weights(self, fps: float) -> tuple[float, NDArray, float]:
        """Square-root prior weights per frame at ``fps``: phase, root pose (6,), style change."""
        o = self.opt
        dt2 = 1.0 / fps**2
        w_mu = 1.0 / (o.sigma_mu_accel * dt2)
        w_g = np.array([1.0 / (o.sigma_root_accel * dt2)] * 3 + [1.0 / (o.sigma_rot_accel * dt2)] * 3)
        return w_mu, w_g, 1.0 / (o.sigma_alpha_rate / np.sqrt(fps))

    def _priors(
        self, f: int, prev_mu: NDArray, prev_g: NDArray, alpha_hat: NDArray | None, fps: float,
        activity: NDArray | None = None,
    ):  # fmt: skip
        """Linear prior residuals A s - b over the window state s = [alpha, mu (f), g (6f)]."""
        m = self.m
        n_state = m + f + 6 * f
        rows: list[NDArray] = []
        rhs: list = []
        w_mu, w_g, w_alpha = self.frame_weights(fps)
        hist_mu = list(prev_mu)
        hist_g = list(prev_g)
        for j in range(f):
            # second difference x_j - 2 x_{j-1} + x_{j-2}; earlier frames may be fixed history
            coeffs = [(j, 1.0), (j - 1, -2.0), (j - 2, 1.0)]
            if any(k < -len(hist_mu) for k, _ in coeffs):
                continue
            a_mu = np.zeros(n_state)
            b_mu = 0.0
            a_g = np.zeros((6, n_state))
            b_g = np.zeros(6)
            for k, c in coeffs:
                if k >= 0:
                    a_mu[m + k] = c * w_mu
                    a_g[:, m + f + 6 * k : m + f + 6 * k + 6] = np.diag(c * w_g)
                else:
                    b_mu -= c * w_mu * hist_mu[k]
                    b_g -= c * w_g * hist_g[k]
            rows.append(a_mu[None])
            rhs.append([b_mu])
            rows.append(a_g)
            rhs.append(b_g)
        if self.model.cyclic and self.opt.cadence_prior > 0:
            rate, sd = self._cadence(fps)
            w = np.sqrt(self.opt.cadence_prior) / sd
            for j in range(f):
                # (mu_j - mu_{j-1} - rate * activity_j) / sd, the previous phase possibly fixed history
                a = np.zeros(n_state)
                a[m + j] = w
                b = w * rate * (1.0 if activity is None else float(activity[j]))
                if j >= 1:
                    a[m + j - 1] = -w
                elif len(hist_mu):
                    b += w * hist_mu[-1]
                else:
                    continue
                rows.append(a[None])
                rhs.append([b])
        a_alpha = np.zeros((m, n_state))
        a_alpha[:, :m] = np.eye(m) * np.sqrt(self.opt.style_prior) / self._sd_alpha
        rows.append(a_alpha)
        rhs.append(np.zeros(m))
        if alpha_hat is not None:
            a = np.zeros((m, n_state))
            a[:, :m] = np.eye(m) * w_alpha
            rows.append(a)
            rhs.append(alpha_hat * w_alpha)
        return np.concatenate(rows), np.concatenate([np.atleast_1d(np.asarray(r, float)) for r in rhs])

    def _window_fun(self, terms, frames: NDArray, prior_a: NDArray, prior_b: NDArray, fused: bool = True):
        m, f = self.m, len(frames)
        n_state = m + f + 6 * f
        ratio = np.sqrt(self.opt.obs_weight_ratio)
        if (
            fused
            and len(terms) == 1
            and type(terms[0]) is JointProjectionTerm
            and terms[0].huber_px is None
            and not terms[0].camera.distorted
        ):
            return self._fused_fun(terms[0], frames, prior_a, prior_b, ratio)

        def fun(s: NDArray, with_jac: bool):
            alpha, mu, g = s[:m], s[m : m + f], s[m + f :].reshape(f, 6)
            pe, pos, jac = self._pose(mu, alpha, g, with_jac)
            res = [prior_a @ s - prior_b]
            jacs = [prior_a]
            for term in terms:
                r, jp = term.residuals(frames, pos, jac)
                res.append(ratio * r.reshape(-1))
                if with_jac:
                    n_r = r.shape[1]
                    full = np.zeros((f, n_r, n_state))
                    jt = jp[..., 6:]  # d r / d theta, (f, n, D)
                    full[:, :, :m] = jt @ pe.d_alpha
                    full[np.arange(f), :, m + np.arange(f)] = np.einsum("fnd,fd->fn", jt, pe.d_mu)
                    for j in range(f):
                        full[j, :, m + f + 6 * j : m + f + 6 * j + 6] = jp[j, :, :6]
                    jacs.append(ratio * full.reshape(-1, n_state))
            r_all = np.concatenate(res)
            return r_all, (np.concatenate(jacs) if with_jac else None)

        return fun

    def _fused_fun(self, term: JointProjectionTerm, frames: NDArray, prior_a: NDArray, prior_b: NDArray, ratio: float):
        m, f = self.m, len(frames)
        n_state = m + f + 6 * f
        n_obs = 2 * f * len(term.joints)
        arrays = self.skel.kernel_arrays()
        cam = term.camera
        target = np.ascontiguousarray(term._target[frames])
        sw = np.ascontiguousarray(term._sqrt_w[frames] * ratio)
        joints = np.ascontiguousarray(term.joints, dtype=np.int64)
        basis = self.model.pca._basis
        cyclic = self.model.cyclic
        n_prior = len(prior_a)

        def fun(s: NDArray, with_jac: bool):
            r = np.empty(n_prior + n_obs)
            r[:n_prior] = prior_a @ s - prior_b
            jac = np.empty((n_prior + n_obs, n_state)) if with_jac else np.empty((1, 1))
            projection_window(basis, cyclic, *arrays, cam.K, cam.R_cam_world, cam.t_cam_world, target, sw, joints,
                              s, m, f, with_jac, r[n_prior:], jac[n_prior:] if with_jac else jac)  # type: ignore[call-arg]  # fmt: skip
            if not with_jac:
                return r, None
            jac[:n_prior] = prior_a
            return r, jac

        return fun

    # ------------------------------------------------------------ public API
    def track(
        self,
        terms: Sequence,
        n_frames: int,
        fps: float,
        mu0: NDArray | None = None,
        g0: NDArray | None = None,
        alpha0: NDArray | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> TrackResult:
        """Track ``n_frames`` frames taken at ``fps``.

        Parameters
        ----------
        terms : sequence of observation terms
        mu0 : (T,) initial phases, optional (automatic when omitted: see :meth:`initialise`)
        g0 : (6,) or (T, 6) initial root pose, optional (automatic when omitted)
        alpha0 : (m,) initial style (default 0, the mean motion)
        """
        o = self.opt
        k = int(fps // o.max_rate) if o.max_rate else 1
        if k > 1 and -(-n_frames // k) >= 3:
            return self._track_every(k, terms, n_frames, fps, mu0, g0, alpha0, progress)
        f_max = max(1, o.window)
        alpha = np.zeros(self.m) if alpha0 is None else np.asarray(alpha0, float).copy()
        if mu0 is None or g0 is None:
            mu_init, g_init = self.initialise(terms, n_frames, fps)
            mu0 = mu_init if mu0 is None else mu0
            g0 = g_init if g0 is None else g0
        mu_guess = np.asarray(mu0, float)
        g_guess = np.broadcast_to(np.asarray(g0, float), (n_frames, 6)).copy()
        activity = self.limb_activity(terms, n_frames, fps)
        out_alpha = np.zeros((n_frames, self.m))
        out_mu = np.zeros(n_frames)
        out_g = np.zeros((n_frames, 6))
        cost = np.zeros(n_frames)
        iters = np.zeros(n_frames, int)
        reinit: list[int] = []
        s_prev: NDArray | None = None
        alpha_hat: NDArray | None = None
        lm_opt = LMOptions(max_iterations=o.iterations)
        recent: list[float] = []
        last_search = -(10**9)
        hist_from = 0  # first frame of the committed history the priors may lean on
        for t in range(n_frames):
            f = min(f_max, n_frames - t)
            frames = np.arange(t, t + f)
            if s_prev is None:
                mu = mu_guess[frames].copy()
                g = g_guess[frames].copy()
            else:
                mu, g = self._shift(s_prev, f)
                if not self.model.cyclic:
                    # acyclic: the new frame advances at the initial guess's rate (key postures),
                    # so that a clamped, stationary phase before the swing can start moving
                    mu[-1] = mu[-2] + (mu_guess[t + f - 1] - mu_guess[t + f - 2]) if f > 1 else mu[-1]
            s0 = np.concatenate([alpha, mu, g.reshape(-1)])
            hist = slice(max(hist_from, t - 2), t)
            pa, pb = self._priors(f, out_mu[hist], out_g[hist], alpha_hat, fps, activity[frames])
            fun = self._window_fun(terms, frames, pa, pb)
            res = levenberg_marquardt(fun, s0, lm_opt)
            per_frame = res.cost / f
            stalled = self._stalled(out_mu[hist_from:t], activity[hist_from:t], fps)
            if stalled or self._diverged(res.x, per_frame, recent, terms, frames):
                reinit.append(t)
                res, searched, fresh = self._recover(
                    t, f, fun, res, recent, terms, frames, alpha, out_mu, out_g, g_guess, mu_guess, activity,
                    n_frames, fps, may_search=t - last_search >= fps * o.research_s, stalled=stalled,
                )  # fmt: skip
                last_search = t if searched else last_search
                if fresh:  # a fresh start: the committed history no longer constrains the priors
                    hist_from, recent = t, []
                per_frame = res.cost / f
            s = res.x
            if not self.model.cyclic:
                # projected step: the acyclic phase lives in [0, 1], where psi has a gradient
                s[self.m : self.m + f] = np.clip(s[self.m : self.m + f], 0.0, 1.0)
            alpha = s[: self.m].copy()
            alpha_hat = alpha.copy()
            out_alpha[t] = alpha
            out_mu[t] = s[self.m]
            out_g[t] = s[self.m + f : self.m + f + 6]
            cost[t] = per_frame
            iters[t] = res.iterations
            recent = ([*recent, per_frame])[-30:]
            s_prev = s
            if progress and (t % 25 == 0 or t == n_frames - 1):
                progress(t + 1, n_frames)
        angles = self.model.angles(out_mu, out_alpha)
        joints = joint_positions(self.skel, out_g, angles)
        return TrackResult(out_alpha, out_mu, out_g, angles, joints, cost, iters, self.skel, fps, reinit)

    def _track_every(self, k, terms, n_frames, fps, mu0, g0, alpha0, progress) -> TrackResult:
        """Track every k-th frame at fps / k, then interpolate to every frame: phase, root pose
        and style linearly (extrapolated past the last tracked frame), poses from the model."""
        idx = np.arange(0, n_frames, k)
        g_sub = None if g0 is None else (np.asarray(g0, float)[idx] if np.ndim(g0) == 2 else g0)
        fine = Tracker(self.model, self.skel, replace(self.opt, max_rate=None))
        report = (lambda i, total: progress(min(n_frames, i * k), n_frames)) if progress else None
        coarse = fine.track([term.subset(idx) for term in terms], len(idx), fps / k,
                            None if mu0 is None else np.asarray(mu0, float)[idx], g_sub, alpha0, report)  # fmt: skip
        t = np.arange(n_frames) / k

        def interp(x: NDArray) -> NDArray:
            flat = x.reshape(len(x), -1)
            slope = flat[-1] - flat[-2]
            out = np.stack([np.interp(t, np.arange(len(x)), c) for c in flat.T], axis=1)
            late = t > len(x) - 1
            out[late] = flat[-1] + (t[late] - (len(x) - 1))[:, None] * slope
            return out.reshape((n_frames,) + x.shape[1:])

        alpha, mu, g = interp(coarse.alpha), interp(coarse.mu), interp(coarse.g)
        angles = self.model.angles(mu, alpha)
        nearest = np.minimum(np.round(t).astype(int), len(idx) - 1)
        return TrackResult(alpha, mu, g, angles, joint_positions(self.skel, g, angles), coarse.cost[nearest],
                           coarse.iterations[nearest], self.skel, fps, [int(i) * k for i in coarse.reinitialised])  # fmt: skip

    def _recover(
        self, t, f, fun, res, recent, terms, frames, alpha, out_mu, out_g, g_guess, mu_guess, activity,
        n_frames, fps, may_search, stalled=False,
    ):  # fmt: skip
        """A diverged window: restart from the last committed frame (expected cadence, style
        halved towards the mean); if still lost (or the phase has stalled), search phase and
        heading afresh around the last root position (at most every ``research_s``), on priors
        without the committed history, which is what went wrong. Returns the best result,
        whether it searched, and whether the search won (a fresh start)."""
        o = self.opt
        mu_last = out_mu[t - 1] if t > 0 else mu_guess[t]
        base_mu = mu_last + (out_mu[t - 1] - out_mu[t - 2] if t > 1 else 0.0)
        if self.model.cyclic:  # the expected cadence, not a possibly stalled history
            rate = self._cadence(fps)[0] * float(activity[t])
        else:
            rate = out_mu[t - 1] - out_mu[t - 2] if t > 1 else self._rate(n_frames, fps)
        g_r = np.repeat(out_g[t - 1 : t] if t > 0 else g_guess[t : t + 1], f, axis=0)
        s_r = np.concatenate([0.5 * alpha, base_mu + rate * np.arange(f), g_r.reshape(-1)])
        res2 = levenberg_marquardt(fun, s_r, LMOptions(max_iterations=3 * o.iterations))
        if res2.cost < res.cost:
            res = res2
        if not may_search or not (stalled or self._diverged(res.x, res.cost / f, recent, terms, frames)):
            return res, False, False
        root = out_g[t - 1, :3] if t > 0 else None
        pa, pb = self._priors(f, np.zeros(0), np.zeros((0, 6)), None, fps, activity[frames])
        fresh_fun = self._window_fun(terms, frames, pa, pb)
        _, s3 = self._initial_search(terms, n_frames, fps, start=t, root_guess=root)
        if s3 is None:
            return res, True, False
        res3 = levenberg_marquardt(fresh_fun, s3, LMOptions(max_iterations=o.iterations))
        # compare both on the history-free energy: the history is what is in doubt
        r_old, _ = fresh_fun(res.x, False)
        if res3.cost < float(r_old @ r_old):
            return res3, True, True
        return res, True, False

    def limb_activity(self, terms, n_frames: int, fps: float) -> NDArray:
        """Per-frame leg activity in [0, 1] (see :func:`cues.limb_activity`)."""
        return cues.limb_activity(self.skel, terms, n_frames, fps)

    def _cadence(self, fps: float) -> tuple[float, float]:
        """Mean phase advance per frame of the training cycles and its spread (>= 20 %)."""
        d = self.model.durations
        mean = self.model.mean_duration()
        rel = float(np.std(d) / mean) if d is not None and len(d) > 1 else 0.0
        rate = 1.0 / (mean * fps)
        return rate, rate * max(rel, 0.2)

    def _rate(self, n_frames: int, fps: float) -> float:
        """Initial phase advance per frame: the model's mean cycle duration, or the whole sequence."""
        if self.model.cyclic:
            return self._cadence(fps)[0]
        return 1.0 / max(n_frames - 1, 1)

    def _shift(self, s_prev: NDArray, f: int) -> tuple[NDArray, NDArray]:
        m = self.m
        f_prev = (len(s_prev) - m) // 7
        mu_p = s_prev[m : m + f_prev]
        g_p = s_prev[m + f_prev :].reshape(f_prev, 6)
        mu = list(mu_p[1:])
        g = list(g_p[1:])
        while len(mu) < f:
            if len(mu) >= 2:
                mu.append(2 * mu[-1] - mu[-2])
                g.append(2 * g[-1] - g[-2])
            elif len(mu) == 1:
                mu.append(mu[-1] + (mu_p[-1] - mu_p[-2] if f_prev > 1 else 0.0))
                g.append(g[-1])
            else:
                mu.append(mu_p[-1])
                g.append(g_p[-1])
        return np.array(mu[:f]), np.array(g[:f])

    def _stalled(self, mu_hist: NDArray, activity: NDArray, fps: float, seconds: float = 0.5) -> bool:
        """Cyclic models: the legs have moved in the images for ``seconds`` while the phase stood
        (advanced less than a quarter of what the cadence expects) — a stuck state in which the
        style mimics the steps."""
        if not self.model.cyclic:
            return False
        n = round(seconds * fps)
        if len(mu_hist) < n + 1:
            return False
        expected = self._cadence(fps)[0] * float(np.sum(activity[-n:]))
        return expected > 0.2 and (mu_hist[-1] - mu_hist[-n - 1]) < 0.25 * expected

    def _diverged(self, s: NDArray, per_frame: float, recent: list[float], terms, frames) -> bool:
        """A window that went wrong: NaN, a style far outside the prior, a cost jump, or the
        root behind a camera."""
        if not np.all(np.isfinite(s)):
            return True
        alpha = s[: self.m]
        # prior distance of the style; under the prior its square is chi-square with m dofs
        if np.sqrt(np.sum((alpha / self._sd_alpha) ** 2)) > self.opt.max_style_sd + np.sqrt(self.m):
            return True
        if len(recent) >= 5 and per_frame > self.opt.divergence_factor * (np.median(recent) + 1.0):
            return True
        # an invalid pose: the body's root behind (or at) a camera that is meant to see it
        f = len(frames)
        roots = s[self.m + f :].reshape(f, 6)[:, :3]
        for term in terms:
            camera = getattr(term, "camera", None)
            if camera is not None and np.any(camera.to_camera(roots)[:, 2] < 0.1):
                return True
        return False

    def initial_cost(self, terms, n_frames: int, fps: float) -> float:
        """Energy of the best automatic start on the first window (see :meth:`initialise`)."""
        return self._initial_search(terms, n_frames, fps)[0]

    def initialise(self, terms, n_frames: int, fps: float) -> tuple[NDArray, NDArray]:
        """Automatic start (no clicks): grid over initial phase and heading, each refined on
        the first window with the mean style; the best becomes the start, phase advancing at
        the model's mean rate (cyclic) or linearly over the sequence (acyclic)."""
        keyed = None if self.model.cyclic else self.phase_from_hands(terms, n_frames, fps)
        _, s = self._initial_search(terms, n_frames, fps, phases=None if keyed is None else keyed[:2])
        assert s is not None
        mu0, g0 = self._start_from(s, n_frames, fps)
        return (mu0 if keyed is None else keyed), g0

    def phase_from_hands(self, terms, n_frames: int, fps: float) -> NDArray | None:
        """Acyclic models: phase through the key postures of the 2D hand track (see :mod:`cues`)."""
        return cues.phase_from_hands(self.skel, self.model.key_phases, terms, n_frames, fps)

    def _initial_search(
        self,
        terms,
        n_frames: int,
        fps: float,
        start: int = 0,
        root_guess: NDArray | None = None,
        fun=None,
        phases: NDArray | None = None,
    ) -> tuple[float, NDArray | None]:
        """Best of a grid of phases x headings, each refined on the window at ``start``.

        ``phases`` fixes the start phase and rate (two values: mu at ``start`` and ``start + 1``).
        """  # fmt: skip
        if self.m > INIT_COMPONENTS and fun is None:
            # the grid starts from the mean style: search with few eigen-motions, pad the rest with 0
            sub = Tracker(self.model.with_components(INIT_COMPONENTS), self.skel, replace(self.opt, components=None))
            cost, s_sub = sub._initial_search(terms, n_frames, fps, start, root_guess, None, phases)
            if s_sub is None:
                return cost, None
            return cost, np.concatenate(
                [s_sub[:INIT_COMPONENTS], np.zeros(self.m - INIT_COMPONENTS), s_sub[INIT_COMPONENTS:]]
            )
        o = self.opt
        f = min(max(1, o.window), n_frames - start)
        frames = np.arange(start, start + f)
        rate = self._rate(n_frames, fps)
        if root_guess is None:
            root_guess = self._root_guess(terms, start)
        if phases is not None:
            rate = float(phases[1] - phases[0])
            phase_grid = [float(phases[0])]
        else:
            phase_grid = list(np.arange(o.init_phases) / o.init_phases) if self.model.cyclic else [0.0]
        headings = np.arange(o.init_headings) * 2 * np.pi / o.init_headings
        if fun is None:
            pa, pb = self._priors(f, np.zeros(0), np.zeros((0, 6)), None, fps)
            fun = self._window_fun(terms, frames, pa, pb)
        frames = frames - start
        best: tuple[float, NDArray | None] = (np.inf, None)
        for ph in phase_grid:
            for hd in headings:
                g = np.tile(np.concatenate([root_guess, [hd, 0.0, 0.0]]), (f, 1))
                s0 = np.concatenate([np.zeros(self.m), ph + rate * frames, g.reshape(-1)])
                res = levenberg_marquardt(fun, s0, LMOptions(max_iterations=6))
                if res.cost < best[0]:
                    best = (res.cost, res.x)
        return best

    def _start_from(self, s: NDArray, n_frames: int, fps: float) -> tuple[NDArray, NDArray]:
        f = min(max(1, self.opt.window), n_frames)
        rate = self._rate(n_frames, fps)
        mu0 = s[self.m] + rate * np.arange(n_frames)
        g0 = np.tile(s[self.m + f : self.m + f + 6], (n_frames, 1))
        return mu0, g0

    def _root_guess(self, terms, frame: int = 0) -> NDArray:
        return cues.root_guess(self.skel, terms, frame)
