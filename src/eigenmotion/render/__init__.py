"""Rendering mocap into images: the body's ellipsoids ray-cast through a camera (depth, part
labels, silhouettes), textured in each part's own frame and shaded, over a cluttered
background, with sensor noise and blur — the inputs of every image cue, with their truth."""

from .raycast import CameraRays, RayCast, cast, cast_pixels_reference, cast_reference
from .scene import CameraViewError, MocapScene, joints_in_image, mocap_scene, view_problem
from .sequence import RenderedFrames, Renderer, RenderOptions, body_volume_for, render_sequence

__all__ = [
    "CameraRays",
    "CameraViewError",
    "MocapScene",
    "RayCast",
    "RenderOptions",
    "RenderedFrames",
    "Renderer",
    "body_volume_for",
    "cast",
    "cast_pixels_reference",
    "cast_reference",
    "joints_in_image",
    "mocap_scene",
    "render_sequence",
    "view_problem",
]
