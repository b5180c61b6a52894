"""The body's volume: ellipsoids attached to the skeleton's bones (the paper's "volumetric
primitives attached to an articulated skeleton"), placed on a posed body with their
derivatives, and rays cast against them."""

from .volume import PARTS, BodyVolume, PlacedVolume

__all__ = ["PARTS", "BodyVolume", "PlacedVolume"]
