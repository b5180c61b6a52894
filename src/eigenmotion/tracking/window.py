"""The sliding-window tracker (section 4): style, per-frame phase and global pose by LM.

At time t the unknowns are S_t = [alpha, mu_t..mu_{t+f-1}, g_t..g_{t+f-1}] (eq. 7, see
:class:`~eigenmotion.tracking.layout.WindowLayout`) and the energy is
F_t = F_obs + F_g + F_mu + F_alpha (eqs. 9-10, :class:`~eigenmotion.tracking.energy.WindowEnergy`);
the estimates of t-1 and t-2 are held fixed in the second-difference priors. Phase is kept
unwrapped (a real number that grows by one per cycle) and read mod 1 by cyclic models, so the
mu prior needs no special case at the wrap. After solving, frame t's estimate is committed and
the window slides.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from ..kinematics import PosedBody, forward, pose_body
from ..models import MotionModel
from ..motion import Motion
from ..skeleton import Skeleton
from . import cues
from .energy import WindowEnergy
from .layout import WindowLayout
from .lm import LMOptions, LMResult, levenberg_marquardt
from .options import TrackerOptions
from .priors import PriorWeights, WindowPrior, cadence
from .protocol import Coarsens, ObservationTerm, SeenByCameras, UsesEstimate


def joint_positions(skel: Skeleton, g: NDArray, angles: NDArray, chunk: int = 4096) -> NDArray:
    """World joints (T, J, 3) of root poses g (T, 6) and angles (T, D), ``chunk`` frames at a
    time: a long sequence needs no (T, J, 3, 3) joint frames at once."""
    out = np.empty((len(g), skel.n_joints, 3))
    for start in range(0, len(g), chunk):
        part = slice(start, start + chunk)
        out[part] = forward(skel, g[part, :3], g[part, 3:], angles[part])
    return out


@dataclass(frozen=True, eq=False)
class TrackResult:
    """What the tracker found, frame by frame.

    Attributes
    ----------
    alpha : (T, m) style per frame
    mu : (T,) unwrapped phase
    g : (T, 6) root pose (translation, m; Euler angles, rad)
    angles : (T, D) joint angles, rad
    joints3d : (T, J, 3) world joint positions, m
    cost : (T,) final window cost when the frame was committed
    iterations : (T,) LM iterations of that window
    skeleton : the body tracked
    fps : frames per second
    reinitialised : frames where a diverged window was restarted
    activity : (T,) the legs' activity the observations showed (see :func:`cues.limb_activity`),
        or None; the refinement and the trust scores reuse it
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
    reinitialised: tuple[int, ...] = ()
    activity: NDArray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "reinitialised", tuple(int(t) for t in self.reinitialised))

    @property
    def n_frames(self) -> int:
        return len(self.mu)

    def motion(self) -> Motion:
        return Motion(self.skeleton, self.g[:, :3], self.g[:, 3:], self.angles, fps=self.fps, source="tracked")


INIT_COMPONENTS = 5  # eigen-motions used by the start search (it starts from the mean style)


@dataclass
class _Run:
    """One track's bookkeeping: its inputs, what has been committed, and the state of the
    divergence checks."""

    terms: Sequence[ObservationTerm]
    n_frames: int
    fps: float
    mu_guess: NDArray  # (T,) the start's phases
    g_guess: NDArray  # (T, 6) the start's root poses
    activity: NDArray  # (T,) leg activity
    style: NDArray  # (m,) the current style
    alpha: NDArray  # (T, m) committed per frame ...
    mu: NDArray
    g: NDArray
    cost: NDArray
    iterations: NDArray
    reinitialised: list[int] = field(default_factory=list)
    s_prev: NDArray | None = None  # the previous window's solution
    alpha_hat: NDArray | None = None  # the previous window's style
    recent: list[float] = field(default_factory=list)  # recent per-frame costs
    last_search: int = -(10**9)  # frame of the last fresh search
    history_from: int = 0  # first committed frame the priors may lean on
    estimating: bool = False  # some term uses the estimate before each frame (UsesEstimate)
    estimated: dict[int, dict[int, tuple]] = field(default_factory=dict)  # term -> frame -> (its data, final)

    def history(self, t: int) -> tuple[NDArray, NDArray]:
        """The (up to two) committed frames before t the window's priors lean on."""
        h = slice(max(self.history_from, t - 2), t)
        return self.mu[h], self.g[h]

    def committed_style(self, t: int) -> NDArray | None:
        """The style committed at the frame before t (None at the first frame, or after a
        fresh start forgot the history)."""
        return self.alpha[t - 1] if t > self.history_from else None


@dataclass(frozen=True, eq=False)
class _Framewise:
    """A term assembled from one term per frame: ``pieces`` maps a frame to the term made for
    it and the frame number that term answers to."""

    pieces: dict[int, tuple[ObservationTerm, int]]
    n_frames: int

    def residuals(self, frames: NDArray, body: PosedBody) -> tuple[NDArray, NDArray | None]:
        parts = []
        for i, t in enumerate(frames):
            term, own = self.pieces[int(t)]
            parts.append(term.residuals(np.array([own]), body.select(slice(i, i + 1))))
        r = np.concatenate([p[0] for p in parts])
        return r, (None if body.jacobian is None else np.concatenate([p[1] for p in parts]))  # type: ignore[misc]

    def observed(self, frames: NDArray) -> NDArray:
        return np.concatenate([self.pieces[int(t)][0].observed(np.array([self.pieces[int(t)][1]])) for t in frames])

    def subset(self, frames: NDArray) -> _Framewise:
        return _Framewise({i: self.pieces[int(t)] for i, t in enumerate(frames)}, len(frames))


class Tracker:
    """Sliding-window LM tracker of a :class:`MotionModel` against observation terms."""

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
        self._weights: dict[float, PriorWeights] = {}  # per frame rate
        self._window_priors: dict[tuple, WindowPrior] = {}  # per (fps, f, history, previous style)

    def with_skeleton(self, skeleton: Skeleton) -> Tracker:
        """The same tracker (model, options) for a body with other rest offsets."""
        if skeleton is self.skel:
            return self
        if skeleton.n_dofs != self.skel.n_dofs:
            raise ValueError("skeleton and model have different joint-angle counts")
        other = copy.copy(self)
        other.skel = skeleton
        return other

    # ---------------------------------------------------------------- the energy
    @property
    def style_sd(self) -> NDArray:
        """(m,) the prior standard deviations of the style, sqrt(lambda_i)."""
        return np.sqrt(self.model.pca.eigenvalues_[: self.m])

    def weights(self, fps: float) -> PriorWeights:
        """The square-root weights of eq. 10's priors at ``fps``."""
        if fps not in self._weights:
            self._weights[fps] = PriorWeights.of(self.model, self.opt, fps, self.m)
        return self._weights[fps]

    def cadence(self, fps: float) -> tuple[float, float]:
        """Mean phase advance per frame of the training cycles and its spread (>= 20 %)."""
        return cadence(self.model, fps)

    def window_energy(
        self,
        terms: Sequence[ObservationTerm],
        frames: NDArray,
        fps: float,
        history_mu: NDArray | None = None,
        history_g: NDArray | None = None,
        alpha_hat: NDArray | None = None,
        activity: NDArray | None = None,
        compiled: bool = True,
    ) -> WindowEnergy:
        """F_t over ``frames`` (see :class:`WindowEnergy`), its priors leaning on the committed
        ``history_mu`` (h,) / ``history_g`` (h, 6) (h <= 2; none by default) and the previous
        window's style ``alpha_hat``; ``activity`` (f,) scales the cadence prior."""
        layout = WindowLayout(self.m, len(frames))
        hist_mu = np.zeros(0) if history_mu is None else np.asarray(history_mu, float)
        hist_g = np.zeros((0, 6)) if history_g is None else np.asarray(history_g, float)
        key = (float(fps), layout.f, len(hist_mu), alpha_hat is not None)
        structure = self._window_priors.get(key)
        if structure is None:  # every window of a track shares one of a few structures
            structure = WindowPrior.build(self.weights(fps), layout, len(hist_mu), alpha_hat is not None)
            self._window_priors[key] = structure
        act = np.ones(layout.f) if activity is None else activity
        prior = structure.rows(hist_mu, hist_g, alpha_hat, act)
        return WindowEnergy(self.model, self.skel, terms, frames, prior, self.opt.obs_weight_ratio, compiled)

    # ------------------------------------------------------------ public API
    def track(
        self,
        terms: Sequence[ObservationTerm],
        n_frames: int,
        fps: float,
        mu0: NDArray | None = None,
        g0: NDArray | None = None,
        alpha0: NDArray | None = None,
        progress: Callable[[int, int], None] | None = None,
        activity: NDArray | None = None,
    ) -> TrackResult:
        """Track ``n_frames`` frames taken at ``fps``.

        Parameters
        ----------
        terms : observation terms, each holding at least ``n_frames`` frames
        mu0 : (T,) initial phases, optional (automatic when omitted: see :meth:`initialise`)
        g0 : (6,) or (T, 6) initial root pose, optional (automatic when omitted)
        alpha0 : (m,) initial style (default 0, the mean motion)
        activity : (T,) the legs' activity (computed from the terms when omitted)
        """
        _check_terms(terms, n_frames)
        o = self.opt
        k = int(fps // o.max_rate) if o.max_rate else 1
        if k > 1 and -(-n_frames // k) >= 3:
            return self._track_every(k, terms, n_frames, fps, mu0, g0, alpha0, progress, activity)
        if mu0 is None or g0 is None:
            mu_init, g_init = self.initialise(terms, n_frames, fps)
            mu0 = mu_init if mu0 is None else mu0
            g0 = g_init if g0 is None else g0
        run = _Run(
            terms=terms,
            n_frames=n_frames,
            fps=fps,
            mu_guess=np.asarray(mu0, float),
            g_guess=np.broadcast_to(np.asarray(g0, float), (n_frames, 6)).copy(),
            activity=self.limb_activity(terms, n_frames, fps) if activity is None else np.asarray(activity, float),
            style=np.zeros(self.m) if alpha0 is None else np.asarray(alpha0, float).copy(),
            alpha=np.zeros((n_frames, self.m)),
            mu=np.zeros(n_frames),
            g=np.zeros((n_frames, 6)),
            cost=np.zeros(n_frames),
            iterations=np.zeros(n_frames, int),
            estimating=any(isinstance(term, UsesEstimate) for term in terms),
        )
        lm_opt = LMOptions(max_iterations=o.iterations)
        for t in range(n_frames):
            f = min(max(1, o.window), n_frames - t)
            frames = np.arange(t, t + f)
            s0 = self._window_start(run, t, f)
            window_terms = self._estimated_terms(run, frames, s0)
            energy = self.window_energy(window_terms, frames, fps, *run.history(t), run.alpha_hat, run.activity[frames])
            res = levenberg_marquardt(energy, s0, lm_opt)
            stalled = self._stalled(run.mu[run.history_from : t], run.activity[run.history_from : t], fps)
            if stalled or self.diverged(res.x, res.cost / f, run.recent, terms, frames, run.committed_style(t)):
                res = self._recover(run, t, energy, res, stalled)
            self._commit(run, t, f, res)
            if progress and (t % 25 == 0 or t == n_frames - 1):
                progress(t + 1, n_frames)
        angles = self.model.angles(run.mu, run.alpha)
        joints = joint_positions(self.skel, run.g, angles)
        return TrackResult(
            run.alpha,
            run.mu,
            run.g,
            angles,
            joints,
            run.cost,
            run.iterations,
            self.skel,
            fps,
            tuple(run.reinitialised),
            run.activity,
        )

    def _window_start(self, run: _Run, t: int, f: int) -> NDArray:
        """The window's start: the previous window shifted by one frame (extrapolated), or the
        initial guess for the first window."""
        layout = WindowLayout(self.m, f)
        if run.s_prev is None:
            return layout.pack(run.style, run.mu_guess[t : t + f], run.g_guess[t : t + f])
        mu, g = self._shift(run.s_prev, f)
        if not self.model.cyclic and f > 1:
            # acyclic: the new frame advances at the initial guess's rate (key postures), so
            # that a clamped, stationary phase before the swing can start moving
            mu[-1] = mu[-2] + (run.mu_guess[t + f - 1] - run.mu_guess[t + f - 2])
        return layout.pack(run.style, mu, g)

    def _estimated_terms(self, run: _Run, frames: NDArray, s0: NDArray) -> Sequence[ObservationTerm]:
        """The window's terms: those whose data depend on the estimate before each frame
        (:class:`UsesEstimate`) made for it from the window's start when the frame first enters
        a window, and again from the committed estimate once the frame before it is committed
        (when it is the window's first frame)."""
        if not run.estimating:
            return run.terms
        t = int(frames[0])
        alpha, mu, g = WindowLayout(self.m, len(frames)).unpack(s0)
        out: list[ObservationTerm] = []
        for i, term in enumerate(run.terms):
            if not isinstance(term, UsesEstimate):
                out.append(term)
                continue
            cache = run.estimated.setdefault(i, {})  # frame -> (its data, made from a committed frame)
            for j in (int(k) for k in frames):
                final = j == t  # the frame before it is committed
                if j in cache and (cache[j][1] or not final):
                    continue
                p = max(j - 1, 0)
                a, m_, g_ = (run.alpha[p], run.mu[p], run.g[p]) if p < t else (alpha, mu[p - t], g[p - t])
                angles = self.model.pose(np.array([m_]), a).pose
                previous = pose_body(self.skel, g_[None, :3], g_[None, 3:], angles)
                cache[j] = (term.at_estimate(np.array([j]), previous), final)
            out.append(_Framewise({int(k): (cache[int(k)][0], int(k)) for k in frames}, term.n_frames))
        return out

    def _commit(self, run: _Run, t: int, f: int, res: LMResult) -> None:
        """Keep frame t of the window's solution and slide."""
        layout = WindowLayout(self.m, f)
        s = res.x.copy()
        if not self.model.cyclic:
            # projected step: the acyclic phase lives in [0, 1], where psi has a gradient
            s[layout.mu] = np.clip(s[layout.mu], 0.0, 1.0)
        alpha, mu, g = layout.unpack(s)
        per_frame = res.cost / f
        run.style = alpha.copy()
        run.alpha_hat = alpha.copy()
        run.alpha[t] = alpha
        run.mu[t] = mu[0]
        run.g[t] = g[0]
        run.cost[t] = per_frame
        run.iterations[t] = res.iterations
        run.recent = [*run.recent, per_frame][-30:]
        run.s_prev = s

    def _track_every(self, k, terms, n_frames, fps, mu0, g0, alpha0, progress, activity) -> TrackResult:
        """Track every k-th frame at fps / k, then interpolate to every frame: phase, root pose
        and style linearly (extrapolated past the last tracked frame), poses from the model."""
        idx = np.arange(0, n_frames, k)
        g_sub = None if g0 is None else (np.asarray(g0, float)[idx] if np.ndim(g0) == 2 else g0)
        fine = Tracker(self.model, self.skel, replace(self.opt, max_rate=None))
        report = (lambda i, total: progress(min(n_frames, i * k), n_frames)) if progress else None
        coarse = fine.track(
            [term.subset(idx) for term in terms],
            len(idx),
            fps / k,
            None if mu0 is None else np.asarray(mu0, float)[idx],
            g_sub,
            alpha0,
            report,
        )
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
        if activity is None:
            activity = self.limb_activity(terms, n_frames, fps)
        return TrackResult(
            alpha,
            mu,
            g,
            angles,
            joint_positions(self.skel, g, angles),
            coarse.cost[nearest],
            coarse.iterations[nearest],
            self.skel,
            fps,
            tuple(int(i) * k for i in coarse.reinitialised),
            np.asarray(activity, float),
        )

    def _recover(self, run: _Run, t: int, energy: WindowEnergy, res: LMResult, stalled: bool) -> LMResult:
        """A diverged window: restart from the last committed frame (expected cadence, style
        halved towards the mean); if still lost (or the phase has stalled), search phase and
        heading afresh around the last root position (at most every ``research_s``), on priors
        without the committed history, which is what went wrong. A fresh start that wins
        forgets the committed history."""
        o, fps = self.opt, run.fps
        f = energy.layout.f
        run.reinitialised.append(t)
        mu_last = run.mu[t - 1] if t > 0 else run.mu_guess[t]
        base_mu = mu_last + (run.mu[t - 1] - run.mu[t - 2] if t > 1 else 0.0)
        if self.model.cyclic:  # the expected cadence, not a possibly stalled history
            rate = self.cadence(fps)[0] * float(run.activity[t])
        else:
            rate = run.mu[t - 1] - run.mu[t - 2] if t > 1 else self._rate(run.n_frames, fps)
        g_r = np.repeat(run.g[t - 1 : t] if t > 0 else run.g_guess[t : t + 1], f, axis=0)
        s_r = energy.layout.pack(0.5 * run.style, base_mu + rate * np.arange(f), g_r)
        res2 = levenberg_marquardt(energy, s_r, LMOptions(max_iterations=3 * o.iterations))
        if res2.cost < res.cost:
            res = res2
        if t - run.last_search < fps * o.research_s:  # no fresh search yet: keep the better of the two
            return res
        if not stalled and not self.diverged(
            res.x, res.cost / f, run.recent, run.terms, energy.frames, run.committed_style(t)
        ):
            return res
        run.last_search = t
        root = run.g[t - 1, :3] if t > 0 else None
        fresh = self.window_energy(energy.terms, energy.frames, fps, activity=run.activity[energy.frames])
        _, s3 = self._initial_search(run.terms, run.n_frames, fps, start=t, root_guess=root)
        if s3 is None:
            return res
        res3 = levenberg_marquardt(fresh, s3, LMOptions(max_iterations=o.iterations))
        # compare both on the history-free energy: the history is what is in doubt
        r_old, _ = fresh(res.x, False)
        if res3.cost < float(r_old @ r_old):
            run.history_from, run.recent = t, []
            return res3
        return res

    def limb_activity(self, terms, n_frames: int, fps: float) -> NDArray:
        """Per-frame leg activity in [0, 1] (see :func:`cues.limb_activity`)."""
        return cues.limb_activity(self.skel, terms, n_frames, fps)

    def _rate(self, n_frames: int, fps: float) -> float:
        """Initial phase advance per frame: the model's mean cycle duration, or the whole sequence."""
        if self.model.cyclic:
            return self.cadence(fps)[0]
        return 1.0 / max(n_frames - 1, 1)

    def _shift(self, s_prev: NDArray, f: int) -> tuple[NDArray, NDArray]:
        f_prev = (len(s_prev) - self.m) // 7
        _, mu_p, g_p = WindowLayout(self.m, f_prev).unpack(s_prev)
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
        expected = self.cadence(fps)[0] * float(np.sum(activity[-n:]))
        return expected > 0.2 and (mu_hist[-1] - mu_hist[-n - 1]) < 0.25 * expected

    def style_distance(self, alpha: NDArray) -> float:
        """The style's distance from the mean in prior sds (its square is chi-square with m
        dofs under the prior)."""
        return float(np.sqrt(np.sum((np.asarray(alpha) / self.style_sd) ** 2)))

    def diverged(
        self,
        s: NDArray,
        per_frame: float,
        recent: Sequence[float],
        terms,
        frames: NDArray,
        style_before: NDArray | None = None,
    ) -> bool:
        """Whether a window's solution ``s`` (cost ``per_frame`` per frame, after the recent
        per-frame costs ``recent``) went wrong: NaN, a style far outside the prior and running
        away (further than ``max_style_jump`` beyond the last committed style,
        ``style_before``; a person who is simply far from the training people, at a steady
        style, is not a divergence), a cost jump, or the root behind (or at) a camera that is
        meant to see it."""
        if not np.all(np.isfinite(s)):
            return True
        layout = WindowLayout(self.m, len(frames))
        alpha, _, g = layout.unpack(s)
        far = self.style_distance(alpha)
        if far > self.opt.max_style_sd + np.sqrt(self.m) and (
            style_before is None or far > self.style_distance(style_before) + self.opt.max_style_jump
        ):
            return True
        if len(recent) >= 5 and per_frame > self.opt.divergence_factor * (np.median(recent) + 1.0):
            return True
        for term in terms:
            if isinstance(term, SeenByCameras):
                if any(np.any(cam.to_camera(g[:, :3])[:, 2] < 0.1) for cam in term.cameras):
                    return True
        return False

    def initialise(self, terms, n_frames: int, fps: float) -> tuple[NDArray, NDArray]:
        """Automatic start (no clicks): grid over initial phase and heading, each refined on
        the first window with the mean style; the best becomes the start, phase advancing at
        the model's mean rate (cyclic) or linearly over the sequence (acyclic)."""
        _check_terms(terms, n_frames)
        keyed = None if self.model.cyclic else self.phase_from_hands(terms, n_frames, fps)
        _, s = self._initial_search(terms, n_frames, fps, phases=None if keyed is None else keyed[:2])
        if s is None:
            raise ValueError("no start found: the start search gave no finite solution on the first window")
        mu0, g0 = self._start_from(s, n_frames, fps)
        return (mu0 if keyed is None else keyed), g0

    def phase_from_hands(self, terms, n_frames: int, fps: float) -> NDArray | None:
        """Acyclic models: phase through the key postures of the hand tracks (see :mod:`cues`)."""
        return cues.phase_from_hands(self.skel, self.model.key_phases, terms, n_frames, fps)

    def _initial_search(
        self,
        terms,
        n_frames: int,
        fps: float,
        start: int = 0,
        root_guess: NDArray | None = None,
        phases: NDArray | None = None,
    ) -> tuple[float, NDArray | None]:
        """Best of a grid of phases x headings, each refined on the window at ``start``.

        ``phases`` fixes the start phase and rate (two values: mu at ``start`` and ``start + 1``).
        Terms that offer a lighter version for the search (:class:`Coarsens`) search with it.
        """
        terms = [term.coarse() if isinstance(term, Coarsens) else term for term in terms]
        if self.m > INIT_COMPONENTS:
            # the grid starts from the mean style: search with few eigen-motions, pad the rest with 0
            sub = Tracker(self.model.with_components(INIT_COMPONENTS), self.skel, replace(self.opt, components=None))
            cost, s_sub = sub._initial_search(terms, n_frames, fps, start, root_guess, phases)
            if s_sub is None:
                return cost, None
            return cost, np.concatenate(
                [s_sub[:INIT_COMPONENTS], np.zeros(self.m - INIT_COMPONENTS), s_sub[INIT_COMPONENTS:]]
            )
        o = self.opt
        f = min(max(1, o.window), n_frames - start)
        frames = np.arange(start, start + f)
        layout = WindowLayout(self.m, f)
        rate = self._rate(n_frames, fps)
        if root_guess is None:
            root_guess = cues.root_guess(self.skel, terms, start)
        if phases is not None:
            rate = float(phases[1] - phases[0])
            phase_grid = [float(phases[0])]
        else:
            phase_grid = list(np.arange(o.init_phases) / o.init_phases) if self.model.cyclic else [0.0]
        headings = np.arange(o.init_headings) * 2 * np.pi / o.init_headings
        energy = self.window_energy(terms, frames, fps)
        steps = np.arange(f)
        best: tuple[float, NDArray | None] = (np.inf, None)
        for ph in phase_grid:
            for hd in headings:
                g = np.tile(np.concatenate([root_guess, [hd, 0.0, 0.0]]), (f, 1))
                res = levenberg_marquardt(
                    energy, layout.pack(np.zeros(self.m), ph + rate * steps, g), LMOptions(max_iterations=6)
                )
                if res.cost < best[0]:
                    best = (res.cost, res.x)
        return best

    def _start_from(self, s: NDArray, n_frames: int, fps: float) -> tuple[NDArray, NDArray]:
        layout = WindowLayout(self.m, min(max(1, self.opt.window), n_frames))
        _, mu, g = layout.unpack(s)
        mu0 = mu[0] + self._rate(n_frames, fps) * np.arange(n_frames)
        return mu0, np.tile(g[0], (n_frames, 1))


def _check_terms(terms: Sequence[ObservationTerm], n_frames: int) -> None:
    if n_frames < 1:
        raise ValueError(f"nothing to track: n_frames = {n_frames}")
    if not len(terms):
        raise ValueError("tracking needs at least one observation term")
    for i, term in enumerate(terms):
        if term.n_frames < n_frames:
            raise ValueError(
                f"observation term {i} ({type(term).__name__}) holds {term.n_frames} frames, "
                f"fewer than the {n_frames} to track"
            )
