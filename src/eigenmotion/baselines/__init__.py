"""Baselines for honest comparisons: no motion prior, and particle filters with the same model and likelihood."""

from .no_prior import track_no_prior
from .particle import ParticleOptions, track_particles

__all__ = ["ParticleOptions", "track_no_prior", "track_particles"]
