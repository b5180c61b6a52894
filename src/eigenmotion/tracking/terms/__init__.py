"""Observation terms, one file each, all speaking :class:`~eigenmotion.tracking.protocol.ObservationTerm`.

- :class:`JointProjectionTerm` (``joints2d``): 2D joint projections through a camera (section 5.1);
- :class:`Joint3DTerm` (``points3d``): 3D joint positions (e.g. triangulated);
- :class:`MultiViewJointTerm` (``multiview``): 2D joint projections through several synchronised cameras;
- :class:`ImplicitSurfaceTerm` (``stereo``): 3D point clouds on the implicit-surface body (section 6.1).
"""

from .joints2d import JointProjectionTerm
from .multiview import MultiViewJointTerm
from .points3d import Joint3DTerm
from .stereo import ImplicitSurfaceTerm, PointClouds

__all__ = ["ImplicitSurfaceTerm", "Joint3DTerm", "JointProjectionTerm", "MultiViewJointTerm", "PointClouds"]
