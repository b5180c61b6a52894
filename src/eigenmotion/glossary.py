"""Conventions used everywhere in eigenmotion, stated once.

Units
    Lengths are metres, angles radians, time seconds, image coordinates pixels.
World frame
    Right-handed, **Y up** (as CMU ASF/AMC and BVH files are), the ground plane is
    y = 0 after :func:`eigenmotion.Motion.on_ground` (readers never move data).
Rotation matrices
    act on column vectors: ``p_world = R_world_joint @ p_joint``.
Euler angles
    are stored in *product order*: a joint with axes ``"zyx"`` has local rotation
    ``R = Rz(a0) @ Ry(a1) @ Rx(a2)``. This is the order in which BVH lists its
    rotation channels. An ASF ``dof rx ry rz`` line means ``R = Rz @ Ry @ Rx``, so
    the ASF reader stores those angles in the order ``rz, ry, rx``.
Quaternions
    are scalar-last ``(x, y, z, w)``, as :mod:`scipy.spatial.transform` uses.
Skeleton conventions
    ``"parent"`` (BVH): ``p_j = p_parent + G_parent @ offset_j``; a joint's rotation moves
    its children. ``"own"`` (ASF bones): ``p_j = p_parent + G_j @ offset_j``; a bone's
    rotation moves its own distal end.
Jacobian column layout of a pose
    ``[root.tx, root.ty, root.tz, root.r0, root.r1, root.r2, dof_0, ..., dof_{D-1}]``
    (see :attr:`eigenmotion.Skeleton.pose_parameter_names`).
Phase
    ``mu`` in [0, 1]; periodic (mod 1) for cyclic motion models, clamped for acyclic ones.
"""

AXES = "xyz"
METRES_PER_INCH = 0.0254
