"""POV-Ray as a reference renderer: our scene's camera, lights and placements in its file format,
its run and its Targa output, and the pixel agreement of its render with ours.

Shared by scripts/bench_povray.py (the primitives scene), scripts/bench_csg.py (CSG) and
scripts/report_formulas.py (formulas against POV-Ray's isosurface).
"""

import os
import subprocess
import time

import numpy as np

from core.render.compare import silhouette_mask

#: Our right-handed Z-up world to POV-Ray's left-handed Y-up one (a reflection, its own inverse).
P = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])


def rotation(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    matrix = np.eye(4)
    matrix[i, i], matrix[i, j], matrix[j, i], matrix[j, j] = c, -s, s, c
    return matrix


def placed(location, *rotations):
    matrix = np.eye(4)
    for axis, angle in rotations:
        matrix = rotation(axis, angle) @ matrix
    matrix[:3, 3] = location
    return matrix


def pov_vector(v):
    return "<" + ", ".join(f"{float(x):.17g}" for x in v) + ">"


def pov_matrix(world_from_local):
    """POV-Ray's ``matrix <...>`` of the placement P·M·P (row-vector convention: 4 rows of 3)."""
    matrix = np.asarray(world_from_local, float)
    linear = P @ matrix[:3, :3] @ P
    translation = P @ matrix[:3, 3]
    rows = list(linear.T) + [translation]
    return "matrix <" + ", ".join(f"{float(x):.17g}" for row in rows for x in row) + ">"


def pov_camera(camera):
    """POV-Ray's (location, direction, right, up) giving our camera's rays, in POV space."""
    world_from_camera = camera.world_from_camera()
    axes, position = world_from_camera[:3, :3], world_from_camera[:3, 3]
    x_min, x_max, y_min, y_max = camera.view_plane()
    direction = axes @ np.array([0.5 * (x_min + x_max), 0.5 * (y_min + y_max), -1.0])
    right = axes[:, 0] * (x_max - x_min)
    up = axes[:, 1] * (y_max - y_min)
    return P @ position, P @ direction, P @ right, P @ up


def pov_header(camera, lights, comment):
    """The lines of a POV-Ray 3.7 file before its objects: version, the ``INDEX`` switch (flat
    object ids), our camera's rays, a transparent background and the point ``lights`` ((name,
    location, watts) with inverse-square fall-off like ours), after the ``comment`` lines."""
    location, direction, right, up = pov_camera(camera)
    lines = [f"// {line}" for line in comment] + [
        "#version 3.7;",
        "#ifndef (INDEX) #declare INDEX = 0; #end",
        "global_settings { assumed_gamma 1.0 max_trace_level 1 #if (INDEX) ambient_light 1 #end }",
        f"camera {{ perspective location {pov_vector(location)} direction {pov_vector(direction)} "
        f"right {pov_vector(right)} up {pov_vector(up)} }}",
        "background { rgbt <0, 0, 0, 1> }",
        "#if (!INDEX)",
    ]
    for name, location, watts in lights:
        # Inverse-square fall-off like ours (POV-Ray's fade: 2/(1 + (d/fade_distance)^2)).
        lines.append(
            f"light_source {{ {pov_vector(P @ np.asarray(location))} rgb 1 "
            f"fade_distance 1 fade_power 2 }}  // {name}, {watts} W"
        )
    lines.append("#end")
    return lines


def run_povray(povray, pov_path, width, height, index=False):
    """Render the file with one thread; returns (wall seconds, (H, W, 4) uint8 RGBA, log)."""
    folder = os.path.dirname(pov_path)
    output = os.path.join(folder, "index.tga" if index else "shaded.tga")
    command = [
        povray,
        f"+I{pov_path}",
        f"+O{output}",
        f"+W{width}",
        f"+H{height}",
        "-D",
        "-A",
        "+UA",
        "+FT",
        "+WT1",
        "File_Gamma=1.0",
    ]
    if index:
        command.append("Declare=INDEX=1")
    began = time.perf_counter()
    done = subprocess.run(
        command, capture_output=True, text=True, cwd=folder, env=dict(os.environ, HOME=folder)
    )
    seconds = time.perf_counter() - began
    if done.returncode != 0:
        raise RuntimeError(f"povray failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return seconds, read_tga(output), done.stderr


def read_tga(path):
    """(H, W, 4) uint8 RGBA, row 0 at the top, of an uncompressed true-colour Targa (``+FT``)."""
    with open(path, "rb") as handle:
        data = handle.read()
    id_length, colour_map, kind = data[0], data[1], data[2]
    width = int.from_bytes(data[12:14], "little")
    height = int.from_bytes(data[14:16], "little")
    bits, descriptor = data[16], data[17]
    if colour_map or kind != 2 or bits not in (24, 32):
        raise ValueError(f"{path}: only uncompressed 24/32-bit true-colour Targa files are read")
    channels = bits // 8
    start = 18 + id_length
    pixels = np.frombuffer(data, np.uint8, width * height * channels, start)
    pixels = pixels.reshape(height, width, channels)
    rgba = np.full((height, width, 4), 255, np.uint8)
    rgba[..., :3] = pixels[..., 2::-1]  # stored as BGR(A)
    if channels == 4:
        rgba[..., 3] = pixels[..., 3]
    # Descriptor bit 5: origin at the top; otherwise the first stored row is the bottom one.
    return rgba if descriptor & 0x20 else rgba[::-1].copy()


def coverage(ours_index, pov_shaded, pov_index):
    """Pixel agreement of our index pass with POV-Ray's alpha and flat object ids."""
    covered = pov_shaded[..., 3] > 127
    ours = ours_index >= 0
    ids = np.where(
        pov_index[..., 3] > 127,
        np.rint(pov_index[..., 0].astype(float) / 255.0 * 16.0).astype(int) - 1,
        -1,
    )
    edges = silhouette_mask(ours_index)
    return dict(
        pixels=int(ours_index.size),
        covered_ours=int(ours.sum()),
        covered_povray=int(covered.sum()),
        coverage_mismatch=int((covered != ours).sum()),
        id_mismatch=int((ids != ours_index).sum()),
        id_mismatch_off_silhouette=int(((ids != ours_index) & ~edges).sum()),
    )
