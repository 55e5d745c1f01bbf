# SPDX-License-Identifier: GPL-3.0-or-later
"""Analytic Surfaces: the extension's entry point.

Blender imports this package as ``bl_ext.<repository>.analytic_surfaces`` and calls
``register()`` / ``unregister()``; everything that touches bpy lives in ``addon/``.
The metadata lives in blender_manifest.toml only (no legacy add-on info dict).
"""

from .addon import register, unregister

__all__ = ["register", "unregister"]
