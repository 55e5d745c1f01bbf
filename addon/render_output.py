"""What a camera render hands back to Blender: its pass list, Image pixels and stored report.

The camera operator (``render.analytic_camera``) offers :data:`PASS_ITEMS`, writes each pass
into a Blender Image (:func:`pass_pixels`) and stores a JSON report on the window manager
(:func:`store_report`, read back by :func:`last_report` in tests and the UI). The engine's
Blender passes use :data:`DEPTH_BACKGROUND` too.
"""

import json

import numpy as np

#: Passes as Blender enum items (identifier, label, description).
PASS_ITEMS = (
    ("DEPTH", "Depth", "Camera-space depth (Cycles' Z pass)"),
    ("NORMAL", "Normal", "World-space geometric normal"),
    ("INDEX", "Object Index", "Index of the analytic object hit (−1: none)"),
    ("UV", "UV", "Surface parameters"),
    ("SHADED", "Shaded", "Lambert shading from the scene's lights, with shadows, over the world"),
)

#: Depth written to Blender Images where nothing is hit (Cycles' Z pass writes 1e10 there).
DEPTH_BACKGROUND = 1.0e10

#: Window-manager ID property holding the last render's report (JSON), read by tests and the UI.
REPORT_KEY = "analytic_surfaces_last_render"


def pass_pixels(name, image):
    """Blender Image pixels (bottom row first, RGBA float, flat) of a pass's raw values."""
    height, width = image.shape[:2]
    rgba = np.zeros((height, width, 4), dtype=np.float32)
    rgba[..., 3] = 1.0
    if name == "depth":
        rgba[..., :3] = np.where(np.isfinite(image), image, DEPTH_BACKGROUND)[..., None]
    elif name == "index":
        rgba[..., :3] = image[..., None]
    elif name in ("normal", "uv"):
        channels = image.shape[2]
        rgba[..., :channels] = np.nan_to_num(image, nan=0.0)
    else:
        rgba[..., :3] = image
    return rgba[::-1].ravel()


def report_dict(plan, result, objects, problems, files):
    """JSON-friendly summary of a render: plan lines, ray counts, objects and files written."""
    return {
        "plan": plan.describe(),
        "stats": result.stats,
        "size": list(plan.size),
        "passes": list(plan.passes),
        "objects": [obj.name for obj in objects],
        "problems": problems,
        "files": files,
    }


def store_report(window_manager, report):
    """Store ``report`` (a JSON-friendly dict) as the last render's, replacing any before it."""
    window_manager[REPORT_KEY] = json.dumps(report)


def last_report(window_manager):
    """The last render's report (dict), or None."""
    text = window_manager.get(REPORT_KEY)
    return None if text is None else json.loads(text)
