"""How each supported skeleton family's points map onto the canonical joints.

A canonical joint maps to one source point, or to the mean of several (``"a+b"``).
The CMU ASF/AMC family and the cgspeed MotionBuilder / 3dsMax BVH conversions of it map
exactly (a BVH joint sits at the start of the ASF bone of the same role); the Daz-friendly
conversion has its own rest pose and places the chest and head points a little differently.
"""

from __future__ import annotations

from ..errors import MotionFileError
from ..skeleton import Skeleton
from .canonical import CANONICAL_JOINTS

FAMILY_MAPS: dict[str, dict[str, str]] = {
    "cmu-asf": {
        "pelvis": "root",
        "l_hip": "lhipjoint",
        "l_knee": "lfemur",
        "l_ankle": "ltibia",
        "l_toe": "lfoot",
        "r_hip": "rhipjoint",
        "r_knee": "rfemur",
        "r_ankle": "rtibia",
        "r_toe": "rfoot",
        "spine": "lowerback",
        "chest": "thorax",
        "neck": "upperneck",
        "head": "head",
        "l_shoulder": "lclavicle",
        "l_elbow": "lhumerus",
        "l_wrist": "lradius",
        "r_shoulder": "rclavicle",
        "r_elbow": "rhumerus",
        "r_wrist": "rradius",
    },
    "cmu-bvh-mb": {
        "pelvis": "Hips",
        "l_hip": "LeftUpLeg",
        "l_knee": "LeftLeg",
        "l_ankle": "LeftFoot",
        "l_toe": "LeftToeBase",
        "r_hip": "RightUpLeg",
        "r_knee": "RightLeg",
        "r_ankle": "RightFoot",
        "r_toe": "RightToeBase",
        "spine": "Spine",
        "chest": "Neck",
        "neck": "Head",
        "head": "Head_end",
        "l_shoulder": "LeftArm",
        "l_elbow": "LeftForeArm",
        "l_wrist": "LeftHand",
        "r_shoulder": "RightArm",
        "r_elbow": "RightForeArm",
        "r_wrist": "RightHand",
    },
    "cmu-bvh-max": {
        "pelvis": "Hips",
        "l_hip": "LeftHip",
        "l_knee": "LeftKnee",
        "l_ankle": "LeftAnkle",
        "l_toe": "LeftToe",
        "r_hip": "RightHip",
        "r_knee": "RightKnee",
        "r_ankle": "RightAnkle",
        "r_toe": "RightToe",
        "spine": "Chest",
        "chest": "lowerneck",
        "neck": "Head",
        "head": "Head_end",
        "l_shoulder": "LeftShoulder",
        "l_elbow": "LeftElbow",
        "l_wrist": "LeftWrist",
        "r_shoulder": "RightShoulder",
        "r_elbow": "RightElbow",
        "r_wrist": "RightWrist",
    },
    "cmu-bvh-daz": {
        "pelvis": "hip",
        "l_hip": "lThigh",
        "l_knee": "lShin",
        "l_ankle": "lFoot",
        "l_toe": "lFoot_end",
        "r_hip": "rThigh",
        "r_knee": "rShin",
        "r_ankle": "rFoot",
        "r_toe": "rFoot_end",
        "spine": "abdomen",
        "chest": "lCollar+rCollar",
        "neck": "head",
        "head": "leftEye+rightEye",
        "l_shoulder": "lShldr",
        "l_elbow": "lForeArm",
        "l_wrist": "lHand",
        "r_shoulder": "rShldr",
        "r_elbow": "rForeArm",
        "r_wrist": "rHand",
    },
    "canonical": {name: name for name in CANONICAL_JOINTS},
}


def _sources(spec: str) -> list[str]:
    return spec.split("+")


def detect_family(skeleton: Skeleton) -> str:
    """The family whose map names only joints this skeleton has (most specific first)."""
    names = set(skeleton.names)
    for family, mapping in FAMILY_MAPS.items():
        if all(set(_sources(spec)) <= names for spec in mapping.values()):
            return family
    raise MotionFileError(
        "skeleton cannot be mapped onto the canonical body model: its joints match none of the "
        f"families {', '.join(FAMILY_MAPS)} (joints: {', '.join(skeleton.names[:12])}...)"
    )


def point_groups(skeleton: Skeleton, family: str | None = None) -> tuple[str, list[list[int]]]:
    """Family name and, per canonical joint, the source point indices to average."""
    fam = family or detect_family(skeleton)
    mapping = FAMILY_MAPS[fam]
    return fam, [[skeleton.index(n) for n in _sources(mapping[c])] for c in CANONICAL_JOINTS]


def landmark(skeleton: Skeleton, canonical_name: str) -> str:
    """The joint of ``skeleton`` that plays the role of a canonical joint (first of a ``"a+b"`` pair)."""
    if skeleton.family == "canonical":
        return canonical_name
    return _sources(FAMILY_MAPS[detect_family(skeleton)][canonical_name])[0]
