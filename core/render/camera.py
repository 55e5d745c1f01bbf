"""Blender's camera model as plain arrays: one ray per pixel centre.

The view plane follows Blender's ``BKE_camera_params_compute_viewplane`` (the same numbers
``Camera.view_frame`` returns and Cycles renders with):

- the sensor size is ``sensor_height`` for ``sensor_fit='VERTICAL'``, else ``sensor_width``;
- the fit is horizontal for ``'HORIZONTAL'``, vertical for ``'VERTICAL'``, and for ``'AUTO'``
  horizontal when ``pixel_aspect_x · width >= pixel_aspect_y · height``;
- the sensor size (perspective: ``sensor / lens`` at distance 1; orthographic: ``ortho_scale``)
  spans the fitted dimension, the other one follows the pixel aspect ratio
  ``pixel_aspect_y / pixel_aspect_x``;
- ``shift_x``/``shift_y`` move the plane by that fraction of the fitted span;
- the frame has ``resolution · resolution_percentage // 100`` pixels (Blender's integer rule).

Rays are written in the camera's frame with direction (x, y, −1) (perspective) or (0, 0, −1) from
(x, y, 0) (orthographic), then mapped by the camera's ``matrix_world`` with its scale removed, as
Cycles does. So a ray's parameter t *is* the camera-space depth (the distance along the camera's
−Z axis), the quantity of Cycles' Z pass, and the clipping range is simply
``t_min = clip_start``, ``t_max = clip_end``.

Images are (height, width) arrays in reading order: row 0 is the *top* row (Blender's own image
buffers start at the bottom; the add-on flips when it writes them).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..rays import Rays
from ..tolerances import RANGE_EXPONENT

SENSOR_FITS = ("AUTO", "HORIZONTAL", "VERTICAL")
CAMERA_TYPES = ("PERSP", "ORTHO")

#: Blender's largest ``RenderSettings.resolution_x``/``_y`` and ``resolution_percentage``.
RESOLUTION_LIMIT = 65536
PERCENTAGE_LIMIT = 32767


@dataclass(frozen=True)
class Camera:
    """The parameters of a Blender camera and render size that decide its rays.

    Attribute names and defaults are Blender's (``bpy.types.Camera`` and ``RenderSettings``);
    ``kind`` is ``Camera.type`` (``'PERSP'`` or ``'ORTHO'``; panoramic cameras are refused).
    ``matrix_world`` is the camera object's 4×4 world matrix (scale is ignored).
    """

    kind: str = "PERSP"
    lens: float = 50.0
    sensor_width: float = 36.0
    sensor_height: float = 24.0
    sensor_fit: str = "AUTO"
    ortho_scale: float = 6.0
    shift_x: float = 0.0
    shift_y: float = 0.0
    clip_start: float = 0.1
    clip_end: float = 1000.0
    resolution_x: int = 1920
    resolution_y: int = 1080
    resolution_percentage: int = 100
    pixel_aspect_x: float = 1.0
    pixel_aspect_y: float = 1.0
    matrix_world: tuple = field(default_factory=lambda: tuple(map(tuple, np.eye(4))))

    def __post_init__(self):
        if self.kind not in CAMERA_TYPES:
            raise ValueError(
                f"kind must be one of {CAMERA_TYPES} (panoramic cameras are not "
                f"supported), got {self.kind!r}"
            )
        if self.sensor_fit not in SENSOR_FITS:
            raise ValueError(f"sensor_fit must be one of {SENSOR_FITS}, got {self.sensor_fit!r}")
        from ..validation import _float_array, _real, non_negative, positive

        for name in (
            "lens",
            "sensor_width",
            "sensor_height",
            "ortho_scale",
            "pixel_aspect_x",
            "pixel_aspect_y",
        ):
            positive(name, getattr(self, name))
        for name in ("shift_x", "shift_y"):
            if not np.isfinite(_real(name, getattr(self, name), "a finite number")):
                raise ValueError(f"{name} must be a finite number, got {getattr(self, name)!r}")
        non_negative("clip_start", self.clip_start)
        positive("clip_end", self.clip_end)
        # Blender's own limits of RenderSettings: resolution 4..65536 (we allow 1), 1..32767 %.
        for name, limit in (
            ("resolution_x", RESOLUTION_LIMIT),
            ("resolution_y", RESOLUTION_LIMIT),
            ("resolution_percentage", PERCENTAGE_LIMIT),
        ):
            value = getattr(self, name)
            whole = (isinstance(value, (int, np.integer)) and not isinstance(value, bool)) or (
                isinstance(value, (float, np.floating))
                and np.isfinite(value)
                and float(value).is_integer()
            )
            if not whole or not 1 <= value <= limit:
                raise ValueError(f"{name} must be an integer from 1 to {limit}, got {value!r}")
        if not (0.0 <= self.clip_start < self.clip_end):
            raise ValueError(
                f"clip_start and clip_end must satisfy 0 <= clip_start < clip_end, "
                f"got {self.clip_start!r}, {self.clip_end!r}"
            )
        width, height = self.size
        if width < 1 or height < 1:
            raise ValueError(
                f"the frame must have at least one pixel, got {width}×{height} "
                f"(resolution {self.resolution_x}×{self.resolution_y} at "
                f"{self.resolution_percentage}%)"
            )
        matrix = _float_array("matrix_world", self.matrix_world, "a 4×4 matrix")
        if matrix.shape != (4, 4) or not np.isfinite(matrix).all():
            raise ValueError(f"matrix_world must be a finite 4×4 matrix, got shape {matrix.shape}")

    # -- frame ---------------------------------------------------------------------------------
    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels: ``resolution · percentage // 100`` (Blender's rule)."""
        return (
            int(self.resolution_x) * int(self.resolution_percentage) // 100,
            int(self.resolution_y) * int(self.resolution_percentage) // 100,
        )

    @property
    def is_perspective(self) -> bool:
        """Whether the camera is perspective (``kind`` ``'PERSP'``); else orthographic."""
        return self.kind == "PERSP"

    def fit(self) -> str:
        """Which frame dimension the sensor spans.

        Returns
        -------
        {'HORIZONTAL', 'VERTICAL'}
        """
        width, height = self.size
        if self.sensor_fit == "AUTO":
            return (
                "HORIZONTAL"
                if self.pixel_aspect_x * width >= self.pixel_aspect_y * height
                else "VERTICAL"
            )
        return self.sensor_fit

    def view_plane(self) -> tuple[float, float, float, float]:
        """The frame's extent in camera space.

        At distance 1 in front of a perspective camera (z = −1), or in the camera's own plane
        (z = 0) for an orthographic one.

        Returns
        -------
        x_min, x_max, y_min, y_max : float
        """
        width, height = self.size
        y_scale = self.pixel_aspect_y / self.pixel_aspect_x
        if self.is_perspective:
            sensor = self.sensor_height if self.sensor_fit == "VERTICAL" else self.sensor_width
            span = sensor / self.lens
        else:
            span = self.ortho_scale
        fitted = width if self.fit() == "HORIZONTAL" else y_scale * height
        pixel = span / fitted
        dx, dy = self.shift_x * fitted, self.shift_y * fitted
        return (
            (-0.5 * width + dx) * pixel,
            (0.5 * width + dx) * pixel,
            (-0.5 * y_scale * height + dy) * pixel,
            (0.5 * y_scale * height + dy) * pixel,
        )

    def world_from_camera(self) -> np.ndarray:
        """The camera's matrix_world with the scale removed from its columns.

        Returns
        -------
        (4, 4) float

        Raises
        ------
        ValueError
            Where a column of matrix_world has zero length.
        """
        matrix = np.array(self.matrix_world, dtype=np.float64)
        linear = matrix[:3, :3]
        lengths = np.linalg.norm(linear, axis=0)
        if not (lengths > 0.0).all():
            raise ValueError("matrix_world has a zero scale: the camera has no orientation")
        matrix[:3, :3] = linear / lengths
        return matrix

    def pixel_coordinates(self, rows: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The camera-space (x, y) of the pixel centres of image rows.

        Parameters
        ----------
        rows : (R,) int, optional
            Image rows (0 = top); every row by default.

        Returns
        -------
        x, y : (R · width,) float
            Row-major: pixel (r, c) is entry ``r_index · width + c``.
        """
        width, height = self.size
        rows = np.arange(height) if rows is None else np.asarray(rows)
        x_min, x_max, y_min, y_max = self.view_plane()
        x = x_min + (np.arange(width) + 0.5) * ((x_max - x_min) / width)
        y = y_max - (rows + 0.5) * ((y_max - y_min) / height)
        xx, yy = np.meshgrid(x, y)
        return xx.ravel(), yy.ravel()

    def rays(self, rows: ArrayLike | None = None, columns: ArrayLike | None = None) -> Rays:
        """World-space camera rays through the pixel centres of ``rows`` (default: all).

        t is the camera-space depth of a point (see the module docstring); rays are clipped to
        [clip_start, clip_end).

        Parameters
        ----------
        rows : (R,) int, optional
            Image rows (0 = top); every row by default.
        columns : (C,) int, optional
            Image columns of those rows; every column by default. The rays of a subset are
            the same numbers as the matching rows of the whole frame's rays (the same sums).

        Returns
        -------
        Rays
            ``R · C`` rays, row-major: pixel (rows[i], columns[j]) is ray ``i · C + j``.
        """
        every_x, every_y, rotation, position = _ray_basis(self)
        rows = np.arange(every_y.size) if rows is None else np.asarray(rows)
        x = every_x if columns is None else every_x[np.asarray(columns)]
        y = every_y[rows]
        count = rows.size * x.size
        # The camera-space point (x, y, z) maps to x·X + y·Y + z·Z (the rotation's columns): a
        # per-column term plus a per-row term, broadcast over the frame (no (N, 3) product).
        # Column-major (N, 3) arrays: each world axis is one contiguous array, as the scene's
        # frame maps and box tests read them.
        along_rows = y[:, None] * rotation[:, 1]  # (R, 3)
        if self.is_perspective:
            along_columns = x[:, None] * rotation[:, 0] - rotation[:, 2]  # (C, 3)
            directions = _row_column_sums(along_rows, along_columns)
            origins = np.empty((count, 3), order="F")
            origins[:] = position
        else:
            along_columns = x[:, None] * rotation[:, 0] + position
            origins = _row_column_sums(along_rows, along_columns)
            directions = np.empty((count, 3), order="F")
            directions[:] = -rotation[:, 2]
        # Finite by construction (the camera's parameters are checked): no validation pass.
        in_range = self._rays_in_range(every_x, every_y, position)
        return Rays._trusted(
            origins,
            directions,
            np.full(count, float(self.clip_start)),
            np.full(count, float(self.clip_end)),
            in_range,
        )

    def _rays_in_range(self, every_x, every_y, position):
        """Whether the camera's rays lie in float64's comfortable range (``core.rays.in_range``).

        They do when the camera's position and view plane do: |d|∞ ≥ 1/√3 (a unit −Z plus a
        view-plane offset), bounded by the plane's extent.

        Parameters
        ----------
        every_x, every_y : (W,) and (H,) float
            The pixel centres' camera-space coordinates.
        position : (3,) float
            The camera's world position.

        Returns
        -------
        bool
        """
        limit = 2.0**RANGE_EXPONENT
        reach = float(np.abs(every_x).max() + np.abs(every_y).max())
        place = float(np.abs(position).max())
        if self.is_perspective:
            return place <= limit and reach + 1.0 <= limit
        return place + reach <= limit


def _row_column_sums(along_rows, along_columns):
    """The (R·C, 3) column-major array of every row's term plus every column's, row-major.

    Each world axis is one contiguous array, as the scene's frame maps and box tests read them.

    Parameters
    ----------
    along_rows : (R, 3) float
    along_columns : (C, 3) float

    Returns
    -------
    (R · C, 3) float, Fortran order
        Entry i·C + j is along_rows[i] + along_columns[j].
    """
    rows, columns = along_rows.shape[0], along_columns.shape[0]
    out = np.empty((rows * columns, 3), order="F")
    for axis in range(3):
        np.add(
            along_rows[:, None, axis],
            along_columns[None, :, axis],
            out=out[:, axis].reshape(rows, columns),
        )
    return out


@functools.lru_cache(maxsize=16)
def _ray_basis(camera):
    """What every tile's rays are made of, computed once per camera.

    The camera-space x of every column's and y of every row's pixel centre, and the camera's
    rotation (3, 3) and position (3,).
    """
    width, height = camera.size
    x_min, x_max, y_min, y_max = camera.view_plane()
    x = x_min + (np.arange(width) + 0.5) * ((x_max - x_min) / width)
    y = y_max - (np.arange(height) + 0.5) * ((y_max - y_min) / height)
    world_from_camera = camera.world_from_camera()
    basis = x, y, world_from_camera[:3, :3], world_from_camera[:3, 3]
    for values in basis:
        values.flags.writeable = False  # shared by every later call
    return basis


class CroppedCamera:
    """The pixels ``columns`` × ``rows`` of a :class:`Camera`, as a camera of that size.

    A border (Render Region) render: the render engine traces only the region's pixels, and a
    render farm splits one large frame into such regions.

    What ``core.render.make_plan`` and ``Render`` ask of a camera (``size``, ``rays``,
    ``view_plane``, ``world_from_camera``, ``is_perspective``, the clipping range) for only those
    pixels. Its rays are the full camera's rays of those pixels, bit for bit; its view plane is
    the full plane's sub-rectangle (used only for culling, which has a pixel of margin).

    Parameters
    ----------
    camera : core.render.Camera
    columns : (int, int)
        First and past-the-last image column.
    rows : (int, int)
        First and past-the-last image row, counted from the top (the core's reading order).

    Raises
    ------
    ValueError
        If the columns or rows do not lie in the camera's frame or hold no pixel.
    """

    def __init__(self, camera: Camera, columns: tuple[int, int], rows: tuple[int, int]) -> None:
        width, height = camera.size
        (c0, c1), (r0, r1) = columns, rows
        if not (0 <= c0 < c1 <= width and 0 <= r0 < r1 <= height):
            raise ValueError(
                f"columns {columns} and rows {rows} must lie in the {width}×{height} frame"
            )
        self.camera = camera
        self.columns = (int(c0), int(c1))
        self.rows = (int(r0), int(r1))

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the cropped region in pixels."""
        return self.columns[1] - self.columns[0], self.rows[1] - self.rows[0]

    @property
    def is_perspective(self) -> bool:
        """Whether the full camera is perspective."""
        return self.camera.is_perspective

    @property
    def clip_start(self) -> float:
        """The full camera's clip start (nearest depth traced)."""
        return self.camera.clip_start

    @property
    def clip_end(self) -> float:
        """The full camera's clip end (depth where the rays stop)."""
        return self.camera.clip_end

    def world_from_camera(self) -> np.ndarray:
        """The full camera's world-from-camera matrix (scale removed).

        Returns
        -------
        (4, 4) float
        """
        return self.camera.world_from_camera()

    def view_plane(self) -> tuple[float, float, float, float]:
        """The cropped pixels' extent in camera space.

        Returns
        -------
        x_min, x_max, y_min, y_max : float
        """
        x_min, x_max, y_min, y_max = self.camera.view_plane()
        width, height = self.camera.size
        column, row = (x_max - x_min) / width, (y_max - y_min) / height
        return (
            x_min + self.columns[0] * column,
            x_min + self.columns[1] * column,
            y_max - self.rows[1] * row,
            y_max - self.rows[0] * row,
        )

    def rays(self, rows: ArrayLike | None = None, columns: ArrayLike | None = None) -> Rays:
        """The full camera's rays of the cropped pixels, bit for bit.

        ``Camera.rays`` of a subset gives the same sums as of the whole frame.

        Parameters
        ----------
        rows : (R,) int, optional
            Cropped image rows (0 = top of the crop); every row by default.
        columns : (C,) int, optional
            Cropped columns (0 = left of the crop); every column by default.

        Returns
        -------
        Rays
            ``R · C`` rays, row-major.
        """
        rows = np.arange(self.size[1]) if rows is None else np.asarray(rows)
        columns = np.arange(self.size[0]) if columns is None else np.asarray(columns)
        return self.camera.rays(rows + self.rows[0], columns + self.columns[0])
