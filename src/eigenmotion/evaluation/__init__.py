"""Evaluation: the paper's synthetic tracking protocol and its error measures."""

from .protocol import (
    PAPER9,
    SequenceResult,
    aggregate,
    evaluate_sequence,
    evaluate_sequences,
    joint_angle_error,
    virtual_camera,
)

__all__ = [
    "PAPER9",
    "SequenceResult",
    "aggregate",
    "evaluate_sequence",
    "evaluate_sequences",
    "joint_angle_error",
    "virtual_camera",
]
