"""Camera renders of analytic scenes: Blender's camera model, render plans, Lambert shading.

``Camera`` turns a Blender camera's parameters into one ray per pixel (``CroppedCamera``: only
a border's pixels of it); ``make_plan`` decides what a render must trace for the requested
passes (and reports what it skips); ``Render``/``render`` trace it tile by tile with progress
and cancellation (``trace``), shading with Lambert's law and shadow rays (``shade``);
``Light`` is one of Blender's lamps.
Pure NumPy, like the rest of ``core``.
"""

from .camera import Camera, CroppedCamera
from .images import visualize, write_png
from .lights import Light, spot_attenuation
from .plan import PASSES, RenderPlan, make_plan
from .trace import Render, RenderCancelled, RenderResult, nearest_t, render

__all__ = [
    "Camera",
    "CroppedCamera",
    "Light",
    "PASSES",
    "Render",
    "RenderCancelled",
    "RenderPlan",
    "RenderResult",
    "make_plan",
    "nearest_t",
    "render",
    "spot_attenuation",
    "visualize",
    "write_png",
]
