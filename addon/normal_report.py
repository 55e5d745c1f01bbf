"""Results of the normal check (:mod:`.normal_check`) and the text the UI shows for them.

:class:`ObjectResult` holds one object's verdicts (:class:`MethodResult` per method) and writes
the report lines the operator and ``scripts/check_normals.py`` print; the notes and warnings the
panel shows are here too. No bpy.
"""

from dataclasses import dataclass, field

import numpy as np

from .limits import ANGLE_FLOOR_DEGREES

#: Why ``mesh`` is flagged on a Simple Deform object whose float custom normals Blender kept.
KEPT_NORMALS_NOTE = (
    "Blender kept the preview's float custom normals through Simple Deform "
    "(evaluated corner normals = undeformed ones, largest difference {:.3f}°): "
    "the viewport shading of this deformed preview is not the deformed surface's"
)

#: The panel's warning for the same case (shown without measuring).
SHADING_WARNING = "Simple Deform leaves the float normals undeformed: shading is off"

#: Methods in report order; the last is informational.
METHODS = ("mesh", "ray_cast", "naive")
FLAGGED_METHODS = ("mesh", "ray_cast")


@dataclass
class MethodResult:
    """Angles (degrees) between one method's normals and the exact ones."""

    count: int
    mean: float
    max: float
    flagged: bool
    expected: float = float("nan")  # largest expected error of its samples (degrees)


@dataclass
class ObjectResult:
    """Outcome of one object's check.

    ``error``: why nothing could be compared (flagged). ``mismatch``: why the mesh is not a
    tessellation of the definition (flagged; the normals are then compared on the samples that
    do lie on the surface, if any).
    """

    name: str
    expected: float = float("nan")
    methods: dict = field(default_factory=dict)
    error: str = ""
    mismatch: str = ""
    notes: list = field(default_factory=list)

    @property
    def flagged(self):
        """Whether the object failed the check: an error, a mismatch or a flagged method."""
        return (
            bool(self.error) or bool(self.mismatch) or any(r.flagged for r in self.methods.values())
        )

    def lines(self):
        """The report lines of this object, as the operator and ``check_normals.py`` print them.

        Returns
        -------
        list of str
            One line for an error or no samples; otherwise the mismatch (if any), the expected
            tessellation error, one line per method in :data:`METHODS` order, then the notes.
        """
        if self.error:
            return [f"{self.name}: not checked: {self.error}"]
        out = []
        if self.mismatch:
            out.append(f"{self.name}: FLAGGED: {self.mismatch}")
        if not any(r.count for r in self.methods.values()):
            return out or [f"{self.name}: no samples"]
        out.append(f"{self.name}: expected tessellation error {self.expected:.3f}°")
        for method in METHODS:
            r = self.methods.get(method)
            if r is None:
                continue
            if r.count == 0:
                out.append(f"  {method:8s} no samples")
                continue
            verdict = (
                ("FLAGGED" if r.flagged else "ok") if method in FLAGGED_METHODS else "reference"
            )
            out.append(
                f"  {method:8s} mean {r.mean:8.3f}°  max {r.max:8.3f}°  (expected up to "
                f"{r.expected:.3f}°, {r.count} samples)  {verdict}"
            )
        out.extend(f"  note: {note}" for note in self.notes)
        return out


def verdict(angles, expected, flag=True):
    """Mean/max of the angles; flagged where one exceeds its own expected error + the floor.

    Parameters
    ----------
    angles, expected : (n,) float
        Degrees: each sample's angle to the exact normal and its expected tessellation error.
    flag : bool
        False for a method shown for reference only.

    Returns
    -------
    MethodResult
    """
    if angles.size == 0:
        return MethodResult(0, float("nan"), float("nan"), False)
    beyond = angles > np.maximum(expected, 0.0) + ANGLE_FLOOR_DEGREES
    return MethodResult(
        int(angles.size),
        float(angles.mean()),
        float(angles.max()),
        bool(flag and beyond.any()),
        float(np.max(expected)),
    )
