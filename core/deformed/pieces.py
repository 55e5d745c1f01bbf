"""Conservative deformed boxes of pieces of S, for a BVH over a deformed surface.

S's local box is cut into ``DEFORM_PIECES_PER_AXIS``³ cells, each sampled on a lattice of
``DEFORM_PIECE_LATTICE`` cubes per edge. The deformation D is Lipschitz on each lattice cube Q
with constant L = sup_Q ‖J‖ (J the analytic Jacobian of the whole stack; ‖·‖₂ ≤ ‖·‖_F), and every
point x of Q lies within Q's half-diagonal h of one of its corners c, so

    |D(x) − D(c)| ≤ L·h:

the box of the corners' images padded by L·h contains D(Q). L is the largest ‖J‖_F sampled at
Q's corners times ``DEFORM_LIPSCHITZ_SAFETY`` (Simple Deform's Jacobian varies slowly over a
lattice cube: a twist's ‖J‖ grows linearly with the distance from the axis, a bend's with the
radius). A piece's box is the union of its kept cubes' boxes.

Where S is the zero set of its ``value`` F (a single-part implicit surface), a cube meets S only
if some corner has |F| ≤ L_F·h with L_F = sup_Q |∇F| (same argument for F): cubes failing it are
dropped, and a cell with no kept cube gives no piece, so rays never follow the curve through
empty space.
"""

import numpy as np

from ..tolerances import DEFORM_LIPSCHITZ_SAFETY, DEFORM_PIECE_LATTICE, DEFORM_PIECES_PER_AXIS


def _corner_reduce(values, reduce):
    """Reduce a lattice array (n, n, n, ...) over each cube's 8 corners: (n−1, n−1, n−1, ...)."""
    out = None
    for i in (0, 1):
        for j in (0, 1):
            for k in (0, 1):
                shifted = values[
                    i : values.shape[0] - 1 + i,
                    j : values.shape[1] - 1 + j,
                    k : values.shape[2] - 1 + k,
                ]
                out = shifted if out is None else reduce(out, shifted)
    return out


def piece_boxes(
    local_lo,
    local_hi,
    deform,
    jacobian,
    value=None,
    gradient=None,
    cells=DEFORM_PIECES_PER_AXIS,
    lattice=DEFORM_PIECE_LATTICE,
):
    """Deformed boxes of the pieces of S that S may meet.

    Parameters
    ----------
    local_lo, local_hi : (3,) float
        S's local bounds.
    deform : callable
        (N, 3) undeformed points → (N, 3) deformed points.
    jacobian : callable
        (N, 3) undeformed points → (N, 3, 3) Jacobians of ``deform``.
    value, gradient : callable, optional
        F and ∇F of S where S is exactly {F = 0} inside its bounds; cells S cannot meet are then
        dropped (otherwise every cell is a piece).
    cells, lattice : int
        Cells per axis and lattice cubes per cell edge.

    Returns
    -------
    lo, hi : (P, 3) float
        The pieces' deformed boxes (P ≤ cells³).
    cell_lo, cell_hi : (P, 3) float
        The pieces' undeformed cells.
    """
    count = cells * lattice + 1
    axes = [np.linspace(local_lo[i], local_hi[i], count) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)  # (c, c, c, 3)
    flat = grid.reshape(-1, 3)
    images = deform(flat).reshape(grid.shape)
    stretch = np.sqrt(np.einsum("nij,nij->n", *(jacobian(flat),) * 2)).reshape(grid.shape[:3])
    spacing = (np.asarray(local_hi) - np.asarray(local_lo)) / (cells * lattice)
    half_diagonal = 0.5 * float(np.linalg.norm(spacing))
    # 1. Each lattice cube's deformed box: its corners' images padded by L·h.
    pad = DEFORM_LIPSCHITZ_SAFETY * _corner_reduce(stretch, np.maximum) * half_diagonal
    cube_lo = _corner_reduce(images, np.minimum) - pad[..., None]
    cube_hi = _corner_reduce(images, np.maximum) + pad[..., None]
    # 2. Keep the cubes S may meet: min |F| over the corners ≤ L_F·h.
    n = cells * lattice
    if value is None:
        keep = np.ones((n, n, n), dtype=bool)
    else:
        keep = _cubes_meeting(flat, grid.shape[:3], value, gradient, half_diagonal)
    # 3. A piece per cell with kept cubes: the union of their boxes.
    return _cell_unions(keep, cube_lo, cube_hi, cells, lattice, local_lo, local_hi)


def _cubes_meeting(flat, shape, value, gradient, half_diagonal):
    """Which lattice cubes S may meet: min |F| over their corners ≤ L_F·h.

    Parameters
    ----------
    flat : (c³, 3) float
        The lattice points, c = cells·lattice + 1 per axis.
    shape : (int, int, int)
        (c, c, c).
    value, gradient : callable
        F and ∇F of S.
    half_diagonal : float
        h, a lattice cube's half-diagonal.

    Returns
    -------
    (c − 1, c − 1, c − 1) bool
    """
    magnitude = np.abs(value(flat)).reshape(shape)
    # (|∇F| scaled by its largest component: a large surface's gradient squared overflows)
    grad = gradient(flat)
    top = np.max(np.abs(grad), axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = top[:, 0] * np.linalg.norm(
            np.where(top > 0, grad / np.where(top > 0, top, 1), 0.0), axis=1
        )
    slope = slope.reshape(shape)
    return (
        _corner_reduce(magnitude, np.minimum)
        <= DEFORM_LIPSCHITZ_SAFETY * _corner_reduce(slope, np.maximum) * half_diagonal
    )


def _cell_unions(keep, cube_lo, cube_hi, cells, lattice, local_lo, local_hi):
    """A piece per cell with kept cubes: the union of their boxes, and the cell.

    Parameters
    ----------
    keep : (n, n, n) bool
        The kept lattice cubes, n = cells·lattice.
    cube_lo, cube_hi : (n, n, n, 3) float
        Their deformed boxes.
    cells, lattice : int
    local_lo, local_hi : (3,) float
        S's local bounds.

    Returns
    -------
    lo, hi : (P, 3) float
        The pieces' deformed boxes.
    cell_lo, cell_hi : (P, 3) float
        The pieces' undeformed cells.
    """
    shape = (cells, lattice, cells, lattice, cells, lattice)
    order = (0, 2, 4, 1, 3, 5)
    keep_cells = keep.reshape(shape).transpose(order).reshape(cells**3, -1)
    box_lo = (
        np.where(keep[..., None], cube_lo, np.inf)
        .reshape(shape + (3,))
        .transpose(order + (6,))
        .reshape(cells**3, -1, 3)
        .min(axis=1)
    )
    box_hi = (
        np.where(keep[..., None], cube_hi, -np.inf)
        .reshape(shape + (3,))
        .transpose(order + (6,))
        .reshape(cells**3, -1, 3)
        .max(axis=1)
    )
    used = keep_cells.any(axis=1)
    index = np.stack(np.meshgrid(*(np.arange(cells),) * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    cell_size = (np.asarray(local_hi) - np.asarray(local_lo)) / cells
    cell_lo = np.asarray(local_lo) + index * cell_size
    return box_lo[used], box_hi[used], cell_lo[used], cell_lo[used] + cell_size
