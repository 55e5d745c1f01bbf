"""The development harness: what scripts/ and tests/ share (never shipped: excluded from the zip).

Scripts put the repository root on ``sys.path`` and import from here; pytest has it there already
(pyproject.toml ``pythonpath``). Nothing here imports ``bpy``: Blender's module is passed in, so
the user folder can be isolated before it is imported. This file imports nothing, so that
``scripts/dev.py`` (any python3, no numpy) can import :mod:`harness.extension_build`.

Map
---
Blender (stdlib only)
    :mod:`harness.extension_build`
        Validate and build the zip with Blender's own builder (``blender_ext.py`` of the bpy
        wheel); ``scripts/dev.py build``.
    :mod:`harness.blender`
        ``isolate_user_folder`` (a fresh ``BLENDER_USER_RESOURCES``, the ``BLENDER_USER_*``
        overrides always cleared; before ``import bpy``), ``build_zip``, ``install_zip`` (as a
        user installs it), ``extension`` (a module of the installed copy), ``disable_extension``,
        and for the scripts that also run inside Blender ``script_argv``, ``open_scene``,
        ``close``. Used by tests/addon/conftest.py and scripts/demo.py, render_camera.py,
        compare_cycles.py, check_normals.py, bench_render.py, bench_engine.py.
    :mod:`harness.bench_scene`
        The benchmark scene of bench_render.py and bench_engine.py (needs the installed
        extension).
    :mod:`harness.ray_loops`
        ``bvh_loop``, ``scene_loop``: Blender's ray casts one ray at a time, the baselines of
        accuracy_report.py and bench_kernels.py (mathutils, imported when they run).
Shared helpers (numpy)
    :mod:`harness.timing`
        ``best_time`` (best of N calls and the last result), ``best_seconds``.
    :mod:`harness.geometry`
        ``angles_rad``, ``angles_degrees``: angle between rows of normals, accurate near 0;
        ``look_at``: a camera's ``matrix_world``.
    :mod:`harness.catalogue`
        The shared test surfaces by name (``surfaces``, ``surface`` with constructor options,
        ``labelled``, ``CATALOGUE``, ``IMPLICIT``, ``PARAMETRIC``, ``VASE_PROFILE``).
    :mod:`harness.povray`
        POV-Ray as a reference renderer: camera, lights and placements in its format, its run,
        its Targa output, coverage against ours (bench_povray.py, bench_csg.py,
        report_formulas.py).
Reference implementation (mpmath)
    :mod:`harness.reference`
        60-digit nearest hits of the built-in surfaces from the exact float64 rays
        (``exact_nearest``, ``exact_nearest_placed``).
    :mod:`harness.mp_csg`
        The CSG reference: each leaf's exact roots, then the interval logic (``exact_first``).
    :mod:`harness.mp_formula`
        Formula trees evaluated by mpmath (values, derivatives, intervals' reference).
    :mod:`harness.formula_payloads`
        The hostile formulas (test_security.py proves them refused; report_formulas.py counts
        them).
    :mod:`harness.hostile_cases`
        The core's hostile-input cases (tests/core/test_hostile.py asserts them,
        hostile_report.py counts them).
"""
