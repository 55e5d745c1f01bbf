"""The Markdown report of analytic-versus-Cycles comparison rows (``scripts/compare_cycles.py``).

The numbers are the core's (``core.render.compare.compare``'s counts); this module only formats
them, so the core holds no report text.
"""


def _number(value, digits=3):
    """``value`` to ``digits`` significant digits; an en dash for NaN (nothing compared)."""
    if value != value:  # NaN
        return "–"
    return f"{value:.{digits}g}"


def markdown(rows, title="Analytic render versus Cycles"):
    """A Markdown report of comparison rows.

    Parameters
    ----------
    rows : sequence of dict
        Each a ``label`` (str) with the counts of ``core.render.compare.compare``.
    title : str
        The report's heading.

    Returns
    -------
    str
        The heading, a sentence on what is counted, and one table row per comparison row.
    """
    lines = [
        f"# {title}",
        "",
        "Coverage: pixels where the instance hit differs (either side alone, or different "
        "instances), at silhouettes of the analytic render and off them. Depth and normal: "
        "over the pixels both cover with the same instance, off silhouettes (normal angle "
        "up to sign).",
        "",
        "| preview | pixels | coverage mismatches | at silhouettes | off silhouettes "
        "| analytic only | Cycles only | different object | compared | max \\|Δdepth\\| "
        "| median \\|Δdepth\\| | max normal ° | median normal ° | mean normal ° |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: "
        "| ---: | ---: |",
    ]
    for row in rows:
        lines.append(
            f"| {row['label']} | {row['pixels']} | {row['mismatches']} | {row['at_silhouette']} "
            f"| {row['off_silhouette']} | {row['analytic_only']} | {row['reference_only']} "
            f"| {row['different_object']} | {row['compared']} | {_number(row['depth_max'])} "
            f"| {_number(row['depth_median'])} | {_number(row['normal_max_deg'])} "
            f"| {_number(row['normal_median_deg'])} | {_number(row['normal_mean_deg'])} |"
        )
    return "\n".join(lines) + "\n"
