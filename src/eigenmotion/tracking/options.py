"""Settings of the sliding-window tracker and of the whole-sequence refinement.

The smoothness priors are stated in physical units so that they mean the same at any frame
rate: an acceleration ``sigma_*_accel`` makes a second difference over frames of length dt
have sd ``accel * dt^2``; a random-walk rate ``sigma_*_rate`` (per sqrt(s)) makes the change
between consecutive frames have sd ``rate * sqrt(dt)``. Weights are inverse variances.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TrackerOptions:
    """The sliding window (section 4) and the prior weights of eq. 10.

    Attributes
    ----------
    window : f, frames per window
    iterations : LM iterations per window
    components : eigen-motions the tracker uses (None: the model's m, from Q(m) >= 0.9); more
        fit held-out styles better, the PPCA prior keeping the extra coefficients small
    sigma_root_accel : expected root acceleration, m/s^2
    sigma_rot_accel : expected root angular acceleration, rad/s^2
    sigma_mu_accel : expected phase acceleration, 1/s^2
    sigma_alpha_rate : random-walk rate of the style between windows, per sqrt(s)
    style_prior : weight of the PPCA prior on alpha (in units of its standard deviations)
    cadence_prior : cyclic models: pull of the phase rate towards the training cycles' mean
        rate, in units of their spread (floored at 20 %); keeps the first windows, which have
        no history, from settling on a half- or double-speed phase
    obs_weight_ratio : observation weights against all priors (the paper's w_type / w_s)
    divergence_factor : a window whose cost exceeds this times the recent median diverged
    research_s : at most one fresh phase/heading search per this many seconds
    init_phases : phases of the start search's grid (cyclic models)
    init_headings : headings of the start search's grid
    max_style_sd : a style further than this (plus sqrt(m)) prior sds from the mean diverged,
        when it is also ``max_style_jump`` prior sds further out than the last committed frame's
    max_rate : highest frame rate (Hz) the window runs at; faster sequences are tracked on
        every k-th frame, k = floor(fps / max_rate), and interpolated (the refinement then fits
        every frame); None: every frame. The settings were chosen at 30 frames/s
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
    max_style_jump: float = 1.0
    max_rate: float | None = 30.0


@dataclass(frozen=True)
class RefineOptions:
    """The whole-sequence refinement (:func:`~eigenmotion.tracking.refine`).

    The values were chosen on the training walks (02_01, 06_01, 07_01, 08_01) only.

    Attributes
    ----------
    iterations : LM iterations per solve
    tolerance : LM stops when the relative cost decrease falls below this
    residual_sd : prior sd of the per-frame joint-angle residual delta_t, rad (None: the pose
        stays on the model)
    loose_first_round : the first of the ``noise_rounds`` goes without the residual's
        smoothness prior (a continuation that lets a late phase catch up first)
    global_style : one style for all frames (section 6.3; :func:`fit_global`)
    sigma_root_accel : expected root acceleration, m/s^2 (tighter than the window's: with the
        future in view, a pelvis's real accelerations can be asked for without lag)
    style_prior : weight of the PPCA prior on each frame's style
    sigma_alpha_rate : random-walk rate of the style, per sqrt(s)
    estimate_noise : re-weight each term from the residuals of the previous fit
    noise_floor : the lowest noise level a term is given (its whitened units, e.g. px)
    noise_rounds : refinements, each with the noise re-estimated from the previous fit
    sigma_residual_accel : expected acceleration of the residual, rad/s^2 (None: no
        smoothness asked); a person's departure from the model is smooth, noise is not
    sigma_contact_speed : sd of a planted foot point's speed, m/s (None: no contact prior)
    contact_release : observed foot speeds (m/s) over which the contact prior fades out
    prior_rate : per-frame priors weigh as much per second as at this frame rate (Hz; None:
        counted once per frame)
    chunk_frames : longer sequences are refined in chunks of this many frames
    chunk_overlap : frames two consecutive chunks share
    """

    iterations: int = 30
    tolerance: float = 1e-5
    residual_sd: float | None = 0.05
    loose_first_round: bool = True
    global_style: bool = False
    sigma_root_accel: float = 5.0
    style_prior: float = 0.3
    sigma_alpha_rate: float = 0.5
    estimate_noise: bool = True
    noise_floor: float = 0.1
    noise_rounds: int = 2
    sigma_residual_accel: float | None = 10.0
    sigma_contact_speed: float | None = 0.2
    contact_release: tuple[float, float] = (1.0, 2.0)
    prior_rate: float | None = 30.0
    chunk_frames: int = 400
    chunk_overlap: int = 40
