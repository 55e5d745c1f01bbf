"""Turn pass arrays into display images, and write PNG files without any imaging library.

:func:`visualize` maps a pass to RGBA in [0, 1] (display values, alpha 0 where nothing is hit);
:func:`write_png` writes an 8-bit RGBA PNG with the standard library's ``zlib`` only, to a
temporary file first and then renamed, so a failed or cancelled render never leaves a half-written
file behind.
"""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np
from numpy.typing import ArrayLike

#: Distinct colours for the object-index pass (cycled), display values.
INDEX_PALETTE = np.array(
    [
        [0.90, 0.30, 0.25],
        [0.30, 0.65, 0.90],
        [0.40, 0.80, 0.35],
        [0.95, 0.75, 0.20],
        [0.70, 0.40, 0.85],
        [0.20, 0.80, 0.75],
        [0.95, 0.55, 0.70],
        [0.60, 0.60, 0.60],
        [0.55, 0.35, 0.20],
        [0.10, 0.45, 0.30],
    ]
)


def linear_to_srgb(linear):
    """The sRGB transfer function (IEC 61966-2-1) of linear values, clipped to [0, 1].

    Parameters
    ----------
    linear : (...) float

    Returns
    -------
    (...) float
    """
    linear = np.clip(linear, 0.0, 1.0)
    return np.where(
        linear <= 0.0031308, 12.92 * linear, 1.055 * np.power(linear, 1.0 / 2.4) - 0.055
    )


def visualize(name: str, image: ArrayLike, background: ArrayLike = (0.0, 0.0, 0.0)) -> np.ndarray:
    """The display RGBA in [0, 1] of a pass (see ``RenderResult`` for the layouts).

    - depth: white (near) to dark (far) over the range of depths hit;
    - normal: n·0.5 + 0.5;
    - index: a colour per instance (:data:`INDEX_PALETTE`);
    - uv: (frac(u), frac(v), 0);
    - shaded: linear radiance through the sRGB transfer function (clipped, no tone mapping).

    Parameters
    ----------
    name : str
        The pass (``core.render.PASSES``).
    image : (H, W) or (H, W, k) array
        The pass image.
    background : (3,) float
        RGB where nothing is hit.

    Returns
    -------
    (H, W, 4) float
    """
    height, width = image.shape[:2]
    rgba = np.zeros((height, width, 4))
    rgba[..., :3] = background
    if name == "depth":
        hit = np.isfinite(image)
        if hit.any():
            near, far = image[hit].min(), image[hit].max()
            value = 1.0 - 0.8 * (image - near) / (far - near if far > near else 1.0)
            rgba[hit, :3] = value[hit][:, None]
    elif name == "normal":
        hit = np.isfinite(image).all(axis=-1)
        rgba[hit, :3] = image[hit] * 0.5 + 0.5
    elif name == "index":
        hit = image >= 0
        rgba[hit, :3] = INDEX_PALETTE[image[hit] % len(INDEX_PALETTE)]
    elif name == "uv":
        hit = np.isfinite(image).all(axis=-1)
        rgba[hit, :2] = np.mod(image[hit], 1.0)
    elif name == "shaded":
        hit = np.ones((height, width), bool)
        rgba[..., :3] = linear_to_srgb(image)
    else:
        raise ValueError(f"name must be a pass name, got {name!r}")
    rgba[..., 3] = np.where(hit, 1.0, 0.0 if name != "shaded" else 1.0)
    return rgba


def write_png(path: str | os.PathLike, rgba: ArrayLike) -> str | os.PathLike:
    """Write (H, W, 4) values in [0, 1] (row 0 at the top) as an 8-bit RGBA PNG.

    The file is written beside ``path`` and renamed into place only when complete.

    Parameters
    ----------
    path : str or os.PathLike
    rgba : (H, W, 4) float

    Returns
    -------
    str or os.PathLike
        ``path``.
    """
    rgba = np.asarray(rgba, dtype=np.float64)
    if rgba.ndim != 3 or rgba.shape[2] != 4:
        raise ValueError(f"rgba must have shape (H, W, 4), got {rgba.shape}")
    data = np.round(np.clip(rgba, 0.0, 1.0) * 255.0).astype(np.uint8)
    height, width = data.shape[:2]
    raw = np.concatenate([np.zeros((height, 1), np.uint8), data.reshape(height, -1)], axis=1)

    def chunk(kind, payload):
        body = kind + payload
        return struct.pack(">I", len(payload)) + body + struct.pack(">I", zlib.crc32(body))

    png = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw.tobytes(), 6))
        + chunk(b"IEND", b"")
    )
    temporary = f"{path}.partial"
    with open(temporary, "wb") as handle:
        handle.write(png)
    os.replace(temporary, path)
    return path


def read_png(path):
    """Read back an 8-bit RGBA PNG written by :func:`write_png` (for tests).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    (H, W, 4) uint8
    """
    with open(path, "rb") as handle:
        data = handle.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path} is not a PNG file")
    position, width, height, idat = 8, 0, 0, b""
    while position < len(data):
        (length,) = struct.unpack(">I", data[position : position + 4])
        kind = data[position + 4 : position + 8]
        payload = data[position + 8 : position + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", payload[:10])
            if (depth, colour) != (8, 6):
                raise ValueError("only 8-bit RGBA PNGs written by write_png are read")
        elif kind == b"IDAT":
            idat += payload
        position += 12 + length
    rows = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(height, 1 + 4 * width)
    if (rows[:, 0] != 0).any():
        raise ValueError("only unfiltered PNG rows are read")
    return rows[:, 1:].reshape(height, width, 4).copy()
