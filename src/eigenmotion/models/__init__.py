"""PCA motion models: learning, evaluation psi(mu, alpha), densities, sampling, files."""

from .learn import LearnReport, Segment, is_cyclic, learn, normalise, prepare_trial
from .motion_model import MotionModel
from .pca import PCAMotionModel, PoseEval, sample_phases, spline_weights

__all__ = [
    "LearnReport",
    "MotionModel",
    "PCAMotionModel",
    "PoseEval",
    "Segment",
    "is_cyclic",
    "learn",
    "normalise",
    "prepare_trial",
    "sample_phases",
    "spline_weights",
]
