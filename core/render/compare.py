"""Compare an analytic render with a reference render (Cycles) pass by pass: counts and pictures.

Both sides are given as the same three arrays, rows top-first (see ``RenderResult``):

- ``index`` (H, W) int: which instance covers the pixel, −1 where none;
- ``depth`` (H, W): camera-space depth, ``inf`` where nothing is covered;
- ``normal`` (H, W, 3): unit world normal, NaN where nothing is covered.

:func:`compare` counts the pixels whose coverage differs (either side covers alone, or both cover
different instances) and splits them into those at a silhouette of the analytic render (a pixel
whose 4-neighbourhood holds another instance or the background, :func:`silhouette_mask`) and the
rest; then it measures |Δdepth| and the normal angle on the pixels both cover with the same
instance away from silhouettes (a silhouette pixel mixes two surfaces within its footprint). The
normal angle is taken up to sign: a mesh renderer's "true normal" faces the camera, the core's
geometric normal never flips. :func:`coverage_image` and :func:`depth_image` draw the
differences. Pure NumPy; the report's text is ``harness/compare_report.py``'s.
"""

import numpy as np

#: Colours of :func:`coverage_image` (display RGB).
BACKGROUND = (0.0, 0.0, 0.0)
SILHOUETTE_GREY = (0.45, 0.45, 0.45)  # covered by the analytic render, agreeing
ANALYTIC_ONLY = (1.0, 0.25, 0.2)  # the analytic render covers, the reference does not
REFERENCE_ONLY = (0.2, 0.55, 1.0)  # the reference covers, the analytic render does not
DIFFERENT_OBJECT = (1.0, 0.9, 0.1)  # both cover, different instances

#: Colour scale of :func:`depth_image`, low to high (dark blue, blue, green, yellow, red).
DEPTH_SCALE = np.array(
    [[0.05, 0.05, 0.35], [0.1, 0.35, 0.95], [0.2, 0.8, 0.3], [0.95, 0.85, 0.1], [0.9, 0.1, 0.1]]
)

#: Decades of |Δdepth| shown by :func:`depth_image` below its largest value (log scale).
DEPTH_DECADES = 3.0


def silhouette_mask(index):
    """The pixels whose 4-neighbourhood holds another instance or the background.

    Parameters
    ----------
    index : (H, W) int
        An index pass (−1: background).

    Returns
    -------
    (H, W) bool
    """
    index = np.asarray(index)
    padded = np.pad(index, 1, mode="edge")
    edge = np.zeros(index.shape, bool)
    for dy, dx in ((0, 1), (2, 1), (1, 0), (1, 2)):
        edge |= padded[dy : dy + index.shape[0], dx : dx + index.shape[1]] != index
    return edge


def compare(analytic, reference):
    """Counts and masks of the differences between two renders (dicts of index/depth/normal).

    Returns
    -------
    dict
        ``counts``: JSON-friendly numbers — ``pixels``, ``covered_analytic``,
        ``covered_reference``, ``mismatches``, ``at_silhouette``, ``off_silhouette``,
        ``analytic_only``, ``reference_only``, ``different_object``, ``compared`` (pixels of the
        depth/normal statistics), ``depth_max``, ``depth_median``, ``normal_max_deg``,
        ``normal_median_deg``, ``normal_mean_deg`` (NaN where nothing is compared);
        ``mismatch``, ``edges``, ``same`` (H, W) bool masks; ``depth_error`` (H, W), NaN outside
        the pixels both cover with the same instance; ``angle_deg`` (H, W), likewise.

    Raises
    ------
    ValueError
        If the two index images differ in shape.
    """
    index_a, index_r = np.asarray(analytic["index"]), np.asarray(reference["index"])
    if index_a.shape != index_r.shape:
        raise ValueError(
            f"reference index has shape {index_r.shape}, the analytic render {index_a.shape}"
        )
    covered_a, covered_r = index_a >= 0, index_r >= 0
    mismatch = index_a != index_r
    edges = silhouette_mask(index_a)
    both = ~mismatch & covered_a
    same = both & ~edges
    with np.errstate(invalid="ignore"):
        depth_error = np.where(
            both,
            np.abs(np.asarray(reference["depth"], float) - np.asarray(analytic["depth"], float)),
            np.nan,
        )
        cosine = np.abs(
            np.einsum(
                "ijk,ijk->ij",
                np.asarray(reference["normal"], float),
                np.asarray(analytic["normal"], float),
            )
        )
    angle = np.where(both, np.degrees(np.arccos(np.clip(cosine, 0.0, 1.0))), np.nan)

    def stat(values, reducer):
        return float(reducer(values)) if values.size else float("nan")

    depth_same, angle_same = depth_error[same], angle[same]
    counts = dict(
        pixels=int(index_a.size),
        covered_analytic=int(covered_a.sum()),
        covered_reference=int(covered_r.sum()),
        mismatches=int(mismatch.sum()),
        at_silhouette=int((mismatch & edges).sum()),
        off_silhouette=int((mismatch & ~edges).sum()),
        analytic_only=int((covered_a & ~covered_r).sum()),
        reference_only=int((covered_r & ~covered_a).sum()),
        different_object=int((mismatch & covered_a & covered_r).sum()),
        compared=int(same.sum()),
        depth_max=stat(depth_same, np.max),
        depth_median=stat(depth_same, np.median),
        normal_max_deg=stat(angle_same, np.max),
        normal_median_deg=stat(angle_same, np.median),
        normal_mean_deg=stat(angle_same, np.mean),
    )
    return dict(
        counts=counts,
        mismatch=mismatch,
        edges=edges,
        same=same,
        depth_error=depth_error,
        angle_deg=angle,
    )


def coverage_image(analytic_index, reference_index):
    """The display RGBA of coverage differences, coloured by side over a grey silhouette.

    Grey: both cover the same instance; red: only the analytic render covers; blue: only the
    reference; yellow: both cover, different instances; black: neither.

    Parameters
    ----------
    analytic_index, reference_index : (H, W) int
        The two renders' index passes (−1: background).

    Returns
    -------
    (H, W, 4) float
    """
    index_a, index_r = np.asarray(analytic_index), np.asarray(reference_index)
    rgba = np.ones((*index_a.shape, 4))
    rgba[..., :3] = BACKGROUND
    covered_a, covered_r = index_a >= 0, index_r >= 0
    rgba[covered_a & (index_a == index_r), :3] = SILHOUETTE_GREY
    rgba[covered_a & ~covered_r, :3] = ANALYTIC_ONLY
    rgba[covered_r & ~covered_a, :3] = REFERENCE_ONLY
    rgba[covered_a & covered_r & (index_a != index_r), :3] = DIFFERENT_OBJECT
    return rgba


def depth_scale_range(depth_error):
    """The range of :func:`depth_image`'s log colour scale for a |Δdepth| image.

    Parameters
    ----------
    depth_error : (H, W) float
        NaN where nothing is compared.

    Returns
    -------
    low, high : float
        Both 0 where no difference is positive.
    """
    finite = depth_error[np.isfinite(depth_error)]
    high = float(finite.max()) if finite.size else 0.0
    if high <= 0.0:
        return 0.0, 0.0
    return high * 10.0**-DEPTH_DECADES, high


def depth_image(depth_error, covered=None):
    """The display RGBA of |Δdepth| on a log colour scale (:data:`DEPTH_SCALE`).

    The scale runs from ``DEPTH_DECADES`` decades below the largest difference (and anything
    smaller, zero included) to the largest; pixels without a difference (NaN) are grey where
    ``covered`` (coverage differs there) and black elsewhere.

    Parameters
    ----------
    depth_error : (H, W) float
        |Δdepth|, NaN where nothing is compared.
    covered : (H, W) bool, optional
        Pixels drawn grey where they have no difference.

    Returns
    -------
    (H, W, 4) float
    """
    depth_error = np.asarray(depth_error, float)
    rgba = np.ones((*depth_error.shape, 4))
    rgba[..., :3] = BACKGROUND
    if covered is not None:
        rgba[np.asarray(covered, bool), :3] = SILHOUETTE_GREY
    shown = np.isfinite(depth_error)
    low, high = depth_scale_range(depth_error)
    if shown.any():
        if high > 0.0:
            with np.errstate(divide="ignore"):
                level = (np.log10(np.maximum(depth_error[shown], low)) - np.log10(low)) / (
                    np.log10(high) - np.log10(low)
                )
        else:
            level = np.zeros(int(shown.sum()))
        stops = np.linspace(0.0, 1.0, len(DEPTH_SCALE))
        rgba[shown, :3] = np.stack(
            [np.interp(level, stops, DEPTH_SCALE[:, channel]) for channel in range(3)], axis=1
        )
    return rgba
