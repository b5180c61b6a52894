"""PCA motion models: learning, evaluation psi(mu, alpha), densities, sampling, files.

Learning takes :class:`~eigenmotion.Motion` objects (:func:`learn_motions`); files and folders
are read by :func:`eigenmotion.pipelines.learn`.
"""

from .motion_model import MotionModel
from .pca import PCAMotionModel, PoseEval, sample_phases, spline_weights
from .training import LearnReport, TrainingSegment, is_cyclic, learn_motions, normalise, prepare_trial

__all__ = [
    "LearnReport",
    "MotionModel",
    "PCAMotionModel",
    "PoseEval",
    "TrainingSegment",
    "is_cyclic",
    "learn_motions",
    "normalise",
    "prepare_trial",
    "sample_phases",
    "spline_weights",
]
