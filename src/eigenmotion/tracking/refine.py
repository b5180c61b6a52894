"""Whole-sequence refinement: one sparse LM over every frame of a tracked sequence.

The sliding window (section 4) is causal: frame t is committed seeing only frames up to
t + f - 1. Once a sequence has been tracked, the same energy can be minimised over all
frames at once, so that every frame is informed by its past and its future. The unknowns
are, per frame, the style alpha_t (a random walk; or one style for the whole sequence, the
global mode of section 6.3), the phase mu_t, the root pose g_t and, optionally, a small
joint-angle residual delta_t about the model's pose:

    theta_t = psi(mu_t, alpha_t) + delta_t,   delta_t ~ N(0, residual_sd^2).

The residual lets the pose leave the model's subspace by about as much as a held-out
person's poses do (the walk model's held-out reconstruction error is ~3.3 degrees per joint
angle), so that the motion model acts as a prior rather than a hard constraint; it is also
asked to be smooth in time (a second-difference prior). Because a residual can also fit
observation noise, each term's weight comes from the noise level of the fit: an observation
term whose whitened residuals have RMS s is weighted by 1 / max(s, noise_floor)^2 (the
maximum-likelihood noise level). The sliding window's residuals hold its misfit as well as
the noise, so the refinement runs twice (``noise_rounds``), the second time with the level
re-estimated from the first refined fit; noisy keypoints keep their level, clean ones are
fitted more tightly (down to ``noise_floor``, 0.1 px).

A planted foot does not slide: the model knows, per phase, how likely each ankle and toe is
to be on the floor (learned from the training motions), and the refinement asks those points
to stay still in proportion — unless the images show the foot moving. Under keypoint noise
this is what pins the feet (and through the legs, the body's depth) down.

The body does not change from frame to frame: given a :class:`BodyFit` (a prior over
proportions and the person's height), the rest offsets of the skeleton are unknowns shared by
all frames, estimated jointly with the motion (the person's own proportions, from the 2D
observations alone).

Every prior couples a frame with at most its two predecessors, so the Jacobian is sparse
(its pattern is built once) and, with the unknowns ordered frame by frame, the normal
equations are banded: they are solved by a banded Cholesky factorisation (bordered by the
body's shared unknowns, through the band's Schur complement).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ..cycles import CONTACT_POINTS
from ..kinematics import forward, pose_body
from ..shape import BodyPrior, check_height, stature, stature_gradient, with_offsets
from . import cues
from .banded import FrameBlockJacobian, FrameLayout
from .layout import frame_state_jacobian
from .lm import LMOptions, levenberg_marquardt
from .options import RefineOptions
from .priors import LinearPrior
from .protocol import KnownNoise, ObservationTerm, UsesEstimate
from .window import Tracker, TrackResult


@dataclass(frozen=True)
class BodyFit:
    """Estimate the body's proportions in the refinement.

    People are nearly symmetric (left offsets within 2-7 mm of their right partner's mirror
    image and the spine's sideways offsets within about 10 mm in the bundled subjects); a side
    view sees little of the body's width, and the two priors keep the far side's bones as long
    as the near side's. Observations of consecutive frames are not independent evidence about
    the body, so the body's priors weigh as much against a second of observations at any
    frame rate.

    Attributes
    ----------
    prior : the prior over proportions (offsets / stature)
    height : the person's standing height, m (None: unknown, the result is up to scale and
        the stature is held at the prior's mean)
    sd_height : how tightly the estimated stature keeps to ``height``, m
    sd_symmetry : spread of a left offset about its right partner's mirror image, m (None: off)
    sd_midline : spread of the spine's, neck's and head's sideways offsets, m (None: off)
    prior_rate : at ``fps`` the body's priors count ``fps / prior_rate`` times (Hz; None: once)
    """

    prior: BodyPrior
    height: float | None = None
    sd_height: float = 0.001
    sd_symmetry: float | None = 0.006
    sd_midline: float | None = 0.01
    prior_rate: float | None = 30.0

    def __post_init__(self) -> None:
        if self.height is not None:
            check_height(self.height, "the person's height")

    @property
    def stature(self) -> float:
        return self.prior.mean_stature if self.height is None else self.height


def noise_scales(terms: Sequence[ObservationTerm], frames: NDArray, body, floor: float) -> list[float]:
    """Per term, 1 / max(RMS of its whitened residuals at the posed ``body``, floor): the factor
    that makes its residuals unit-variance. Residuals without an observation (the term's
    ``observed`` mask) are left out of the RMS."""
    scales = []
    for term in terms:
        if isinstance(term, KnownNoise) and term.known_noise:
            scales.append(1.0)
            continue
        r, _ = term.residuals(frames, body)
        r = r[term.observed(frames) & np.isfinite(r)]
        rms = float(np.sqrt(np.mean(r**2))) if r.size else 1.0
        scales.append(1.0 / max(rms, floor))
    return scales


@dataclass
class SequenceEnergy:
    """The whole-sequence energy: ``fun(s, with_jac)`` -> (r, J), its start ``s0``, and
    ``unpack(s)`` -> (alpha (T, m), mu, g, PoseEval, angles). J is a
    :class:`FrameBlockJacobian` (banded normal equations), or sparse in the global mode."""

    fun: Callable[[NDArray, bool], tuple[NDArray, FrameBlockJacobian | sp.csr_matrix | None]]
    s0: NDArray
    unpack: Callable
    mu_slice: slice
    skeleton: Callable = lambda s: None  # the skeleton at ``s`` (with a BodyFit: its estimated offsets)


ANCHOR_WEIGHT = 1e4  # square-root weight holding a chunk's first frames at the previous chunk's values


def sequence_energy(
    tracker: Tracker,
    terms: Sequence,
    start: TrackResult,
    options: RefineOptions,
    first: int = 0,
    last: int | None = None,
    anchor: int = 0,
    scales: Sequence[float] | None = None,
    activity: NDArray | None = None,
    gate: NDArray | None = None,
    body: BodyFit | None = None,
) -> SequenceEnergy:
    """Assemble the energy :func:`refine` minimises over frames ``first..last-1`` of a tracked
    sequence, starting from it (its joint-angle residual included); the first ``anchor``
    frames are held at their start values. ``scales`` (per term), ``activity`` and the contact
    ``gate`` (per frame of the whole sequence, see :func:`contact_gate`) are computed from the
    whole sequence when not given. With ``body``, the skeleton's rest offsets (starting from
    the tracker's) are unknowns too, the last of the state."""
    o, to = options, tracker.opt
    last = len(start.mu) if last is None else last
    m, n, d = tracker.m, last - first, tracker.skel.n_dofs
    fps = start.fps
    n_alpha = m if o.global_style else n * m
    use_delta = o.residual_sd is not None
    o_mu = n_alpha
    o_g = o_mu + n
    o_d = o_g + 6 * n
    o_s = o_d + (n * d if use_delta else 0)
    n_shape = 3 * (tracker.skel.n_joints - 1) if body is not None else 0
    n_state = o_s + n_shape
    frames = np.arange(first, last)
    alpha0 = start.alpha[first:last].mean(0) if o.global_style else start.alpha[first:last].reshape(-1)
    delta0 = start.angles[first:last] - tracker.model.pose(start.mu[first:last], start.alpha[first:last]).pose
    s0 = np.concatenate(
        [alpha0, start.mu[first:last], start.g[first:last].reshape(-1)]
        + ([delta0.reshape(-1)] if use_delta else [])
        + ([tracker.skel.offsets[1:].reshape(-1)] if body is not None else [])
    )

    # ---- linear priors: A s - b, assembled once. Per-frame priors hold per 1 / prior_rate
    # seconds: reweighted by tw so that a second of motion carries the same prior weight at any
    # frame rate (the observations' information grows with the rate; the prior's must not).
    # The style's random walk is a continuous-time prior already, and the global style's one
    # prior is not per frame: those keep their weight.
    tw = np.sqrt(o.prior_rate / fps) if o.prior_rate else 1.0
    weights = tracker.weights(fps).with_root_accel(o.sigma_root_accel, fps)
    sd_alpha = np.sqrt(o.style_prior) / weights.style_sd
    lin = LinearPrior(n_state)
    lin.difference(n, 1, o_mu, weights.mu, 2, scale=tw)
    lin.difference(n, 6, o_g, weights.g, 2, scale=tw)
    if o.global_style:
        lin.diagonal(np.arange(m), sd_alpha)
    else:
        lin.difference(n, m, 0, np.sqrt(fps) / o.sigma_alpha_rate, 1)
        lin.diagonal(np.arange(n * m), np.tile(sd_alpha, n), scale=tw)
    if weights.cadence > 0:
        if activity is None:
            activity = _activity(tracker, terms, start)
        lin.difference(n, 1, o_mu, weights.cadence, 1, target=weights.cadence_rate * activity[first:last], scale=tw)
    if use_delta:
        assert o.residual_sd is not None
        lin.diagonal(o_d + np.arange(n * d), 1.0 / o.residual_sd, scale=tw)
        if o.sigma_residual_accel is not None:
            lin.difference(n, d, o_d, fps**2 / o.sigma_residual_accel, 2, scale=tw)
    if body is not None:
        _body_prior(lin, body, tracker.skel, o_s, fps)
    if anchor > 0:
        held = np.concatenate(
            [np.arange(0 if o.global_style else m * anchor), o_mu + np.arange(anchor), o_g + np.arange(6 * anchor)]
            + ([o_d + np.arange(d * anchor)] if use_delta else [])
        ).astype(int)
        lin.diagonal(held, ANCHOR_WEIGHT, s0[held])
    prior, prior_b = lin.sparse()

    if scales is None:
        scales = whole_sequence_scales(tracker, terms, start, o)
    ratio = np.sqrt(to.obs_weight_ratio)

    def unpack(s: NDArray):
        alpha = np.tile(s[:m], (n, 1)) if o.global_style else s[:n_alpha].reshape(n, m)
        mu, g = s[o_mu:o_g], s[o_g:o_d].reshape(n, 6)
        pe = tracker.model.pose(mu, alpha)
        angles = pe.pose + s[o_d:o_s].reshape(n, d) if use_delta else pe.pose
        return alpha, mu, g, pe, angles

    def skeleton(s: NDArray):
        if body is None:
            return tracker.skel
        offsets = np.zeros_like(tracker.skel.offsets)
        offsets[1:] = s[o_s:].reshape(-1, 3)
        return with_offsets(tracker.skel, offsets)

    # the state columns of each frame: alpha_t (or the shared alpha), mu_t, g_t, delta_t
    t_ = np.arange(n)[:, None]
    col_blocks = [
        np.broadcast_to(np.arange(m), (n, m)) if o.global_style else m * t_ + np.arange(m),
        o_mu + t_,
        o_g + 6 * t_ + np.arange(6),
    ]
    if use_delta:
        col_blocks.append(o_d + d * t_ + np.arange(d))
    frame_cols = np.concatenate(col_blocks, axis=1)  # (n, P)
    layout = FrameLayout(frame_cols, prior, n_shape)
    n_pose = 6 + d

    def chain(jp: NDArray, pe) -> NDArray:
        return frame_state_jacobian(jp, pe, residual=use_delta)

    # a planted foot does not slide: sqrt(p) * (x_t - x_{t-1}) / (sigma dt), p = the model's
    # contact probability at the start's phases (held fixed during the solve)
    contact = None
    if o.sigma_contact_speed is not None and n > 1:
        prob = tracker.model.contact_probability(start.mu[first:last])
        if prob is not None:
            if activity is not None:  # legs still in the images: both feet planted
                still = 1.0 - activity[first:last, None]
                prob = still + (1.0 - still) * prob
            if gate is None:
                gate = contact_gate(tracker, terms, start, o)
            prob = prob * gate[first:last]
            pts = np.array([tracker.skel.index(j) for j in CONTACT_POINTS])
            w_c = tw * np.sqrt(np.minimum(prob[1:], prob[:-1])) * fps / o.sigma_contact_speed  # (n - 1, 4)
            contact = (pts, np.repeat(w_c, 3, axis=1))

    def residuals(s: NDArray, with_jac: bool):
        _, _, g, pe, angles = unpack(s)
        skel = skeleton(s)
        # with a body to estimate, the offsets' derivatives are the posed body's last columns
        posed = pose_body(skel, g[:, :3], g[:, 3:], angles, with_jacobian=with_jac, with_offsets=body is not None)
        pos, jac = posed.positions, posed.jacobian
        res = [prior @ s - prior_b]
        blocks: list[tuple] = []
        for term, scale in zip(terms, scales, strict=True):
            r, jp = term.residuals(frames, posed)
            c = ratio * scale
            res.append(c * r.reshape(-1))
            if with_jac:
                assert jp is not None
                blocks.append(("frame", c * chain(jp, pe)) + ((c * jp[..., n_pose:],) if body is not None else ()))
        if contact is not None:
            pts, w = contact
            x = pos[:, pts].reshape(n, -1)
            res.append((w * (x[1:] - x[:-1])).reshape(-1))
            if with_jac:
                assert jac is not None
                jfull = jac[:, pts].reshape(n, len(pts) * 3, -1)
                jc = chain(jfull, pe)
                pair: tuple = ("pair", -jc[:-1] * w[..., None], jc[1:] * w[..., None])
                if body is not None:
                    js = jfull[..., n_pose:]
                    pair += ((js[1:] - js[:-1]) * w[..., None],)
                blocks.append(pair)
        if body is not None:  # the stature, a function of the bone lengths
            res.append(np.array([(stature(skel) - body.stature) / body.sd_height]))
            if with_jac:
                blocks.append(("shared", stature_gradient(skel.offsets)[1:].reshape(1, -1) / body.sd_height))
        if not with_jac:
            return np.concatenate(res), None
        jac_blocks = FrameBlockJacobian(layout, blocks)
        return np.concatenate(res), (jac_blocks.tosparse() if o.global_style else jac_blocks)

    return SequenceEnergy(residuals, s0, unpack, slice(o_mu, o_g), skeleton)


def _body_prior(lin: LinearPrior, body: BodyFit, skel, o_s: int, fps: float) -> None:
    """The body's prior rows over the offsets at ``o_s``: proportions (offsets / height) about
    the prior's mean, near left-right symmetry, the spine's sideways offsets near zero."""
    n_shape = 3 * (skel.n_joints - 1)
    h = body.stature
    bw = np.sqrt(fps / body.prior_rate) if body.prior_rate else 1.0
    whiten = body.prior.whitening() * bw
    cols_s = o_s + np.arange(n_shape)
    lin.add(
        np.repeat(np.arange(n_shape), n_shape),
        np.tile(cols_s, n_shape),
        (whiten / h).reshape(-1),
        n_shape,
        whiten @ body.prior.mean[1:].reshape(-1),
    )
    names = skel.names
    if body.sd_symmetry is not None:
        pairs = [(j, names.index("r_" + nm[2:])) for j, nm in enumerate(names) if nm.startswith("l_")]
        # (o_l - mirror(o_r)) / sd, mirror = x -> -x
        left = np.array([3 * (j - 1) + c for j, _ in pairs for c in range(3)])
        right = np.array([3 * (k - 1) + c for _, k in pairs for c in range(3)])
        sign = np.tile([1.0, -1.0, -1.0], len(pairs))
        rows = np.arange(len(left))
        lin.add(
            np.concatenate([rows, rows]),
            o_s + np.concatenate([left, right]),
            bw * np.concatenate([np.ones(len(left)), sign]) / body.sd_symmetry,
            len(left),
        )
    if body.sd_midline is not None:
        mid = [j for j, nm in enumerate(names) if j > 0 and nm[:2] not in ("l_", "r_")]
        lin.diagonal(o_s + np.array([3 * (j - 1) for j in mid]), bw / body.sd_midline)


def _activity(tracker: Tracker, terms: Sequence[ObservationTerm], start: TrackResult) -> NDArray:
    """The legs' activity: the tracker's (kept on its result), or read off the terms."""
    if start.activity is not None and len(start.activity) == len(start.mu):
        return start.activity
    return tracker.limb_activity(terms, len(start.mu), start.fps)


def contact_gate(tracker: Tracker, terms: Sequence, start: TrackResult, options: RefineOptions) -> NDArray:
    """(T, 4) in [0, 1]: 1 where the observations allow a foot point to be planted, falling to 0
    as its observed speed (:func:`cues.foot_speed`, at the depths of ``start``) rises through
    ``options.contact_release`` (m/s); 1 where the point is not observed. The model's contact
    probability is multiplied by it, so a wrong phase cannot pin a foot the images show moving."""
    lo, hi = options.contact_release
    v = cues.foot_speed(tracker.skel, terms, start.joints3d, start.fps)
    return np.where(np.isfinite(v), np.clip((hi - np.nan_to_num(v)) / max(hi - lo, 1e-9), 0.0, 1.0), 1.0)


def whole_sequence_scales(tracker: Tracker, terms: Sequence, start: TrackResult, options: RefineOptions) -> list[float]:
    """Each term's noise scale (see :func:`noise_scales`) at the start, over all its frames."""
    if not options.estimate_noise:
        return [1.0] * len(terms)
    body = pose_body(tracker.skel, start.g[:, :3], start.g[:, 3:], start.angles)
    return noise_scales(terms, np.arange(len(start.mu)), body, options.noise_floor)


def refine(
    tracker: Tracker,
    terms: Sequence,
    start: TrackResult,
    options: RefineOptions = RefineOptions(),
    body: BodyFit | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> TrackResult:
    """Refine a tracked sequence over all its frames at once (see the module notes).

    Returns a new :class:`TrackResult` (``angles`` include the residual); ``start`` is returned
    unchanged when the refinement fails to produce a finite solution. With ``body`` the
    skeleton's offsets are estimated too (the result's ``skeleton``); a sequence longer than a
    chunk has them estimated on its first chunk, then is refined with them. ``progress(done,
    total)`` is told the frames refined so far over all rounds, after each chunk.
    """
    o = options
    n = len(start.mu)
    if body is not None and o.global_style:
        raise ValueError("estimating the body needs per-frame styles, not the global mode")
    chunk = max(o.chunk_frames, 2 * o.chunk_overlap + 4)
    if body is not None and n > chunk:
        first = np.arange(chunk)
        part = replace(
            start,
            alpha=start.alpha[first],
            mu=start.mu[first],
            g=start.g[first],
            angles=start.angles[first],
            joints3d=start.joints3d[first],
            cost=start.cost[first],
            iterations=start.iterations[first],
        )
        est = refine(tracker, [term.subset(first) for term in terms], part, o, body).skeleton
        joints = forward(est, start.g[:, :3], start.g[:, 3:], start.angles)
        return refine(
            tracker.with_skeleton(est), terms, replace(start, skeleton=est, joints3d=joints), o, progress=progress
        )
    activity = _activity(tracker, terms, start) if tracker.model.cyclic else None
    current = start
    rounds = max(1, o.noise_rounds) if o.estimate_noise else 1
    for k in range(rounds):
        tracker = tracker.with_skeleton(current.skeleton)
        round_terms = with_estimates(terms, current)
        # the noise level is re-estimated from each round's fit: the window's residuals hold
        # its misfit too, so the first estimate is an upper bound
        scales = whole_sequence_scales(tracker, round_terms, current, o)
        gate = contact_gate(tracker, round_terms, current, o)
        # continuation: a first round without the residual's smoothness prior lets phase and
        # residual settle where the observations put them (e.g. a late first step after the
        # window's restart); the later rounds ask for the smoothness
        loose = o.loose_first_round and k == 0 and rounds > 1
        ok = replace(o, sigma_residual_accel=None) if loose else o
        report = (lambda done, _, k=k: progress(k * n + done, rounds * n)) if progress else None
        solved = _solve_chunks(tracker, round_terms, current, ok, scales, activity, gate, body, report)
        if solved is None:
            if progress:
                progress(rounds * n, rounds * n)
            return start if current is start else current
        current = solved
    return current


def with_estimates(terms: Sequence[ObservationTerm], result: TrackResult) -> list[ObservationTerm]:
    """The terms with data made from ``result`` where they use the estimate of the frame before
    (:class:`UsesEstimate`); the others as they are."""
    if not any(isinstance(term, UsesEstimate) for term in terms):
        return list(terms)
    n = len(result.mu)
    before = np.maximum(np.arange(n) - 1, 0)
    previous = pose_body(result.skeleton, result.g[before, :3], result.g[before, 3:], result.angles[before])
    return [term.at_estimate(np.arange(n), previous) if isinstance(term, UsesEstimate) else term for term in terms]


def _solve_chunks(
    tracker, terms, start: TrackResult, o: RefineOptions, scales, activity, gate, body=None, progress=None
) -> TrackResult | None:
    """One refinement of every frame, chunk by chunk (with ``body``: in one); None when the
    solve is not finite."""
    n = len(start.mu)
    chunk = max(o.chunk_frames, 2 * o.chunk_overlap + 4)
    current, first, cost = start, 0, 0.0
    skel = tracker.skel
    while True:
        last = n if o.global_style or body is not None or n - first <= chunk else first + chunk
        anchor = 0 if first == 0 else 2
        energy = sequence_energy(tracker, terms, current, o, first, last, anchor, scales, activity, gate, body)
        lm_options = LMOptions(max_iterations=o.iterations, tolerance=o.tolerance)
        sol = levenberg_marquardt(energy.fun, energy.s0, lm_options)
        if not np.all(np.isfinite(sol.x)):
            return None
        s = sol.x
        if not tracker.model.cyclic:  # the acyclic phase lives in [0, 1]
            s[energy.mu_slice] = np.clip(s[energy.mu_slice], 0.0, 1.0)
        alpha, mu, g, _, angles = energy.unpack(s)
        skel = energy.skeleton(s)
        part = slice(first, last)
        current = replace(
            current,
            alpha=_put(current.alpha, part, alpha),
            mu=_put(current.mu, part, mu),
            g=_put(current.g, part, g),
            angles=_put(current.angles, part, angles),
        )
        cost += sol.cost
        if progress:
            progress(last, n)
        if last == n:
            break
        first = last - o.chunk_overlap
    joints = forward(skel, current.g[:, :3], current.g[:, 3:], current.angles)
    return replace(current, joints3d=joints, cost=np.full(n, cost / n), skeleton=skel)


def _put(whole: NDArray, part: slice, values: NDArray) -> NDArray:
    out = whole.copy()
    out[part] = values
    return out


def fit_global(tracker: Tracker, terms: Sequence, start: TrackResult, iterations: int = 15) -> TrackResult:
    """One style for the whole sequence, the pose on the model (section 6.3), with the window's
    own priors and weights: :func:`refine` in its global mode."""
    opt = RefineOptions(
        iterations=iterations,
        residual_sd=None,
        global_style=True,
        estimate_noise=False,
        sigma_root_accel=tracker.opt.sigma_root_accel,
        style_prior=tracker.opt.style_prior,
    )
    return refine(tracker, terms, start, opt)
