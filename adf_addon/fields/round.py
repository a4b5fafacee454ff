"""Round a field: offset it out by a radius and back in (a morphological closing), filling creases and gaps.

``f - r + r`` would give back ``f``: the way back in must start from the *distance* to the grown surface, not
from ``f - r``, which inside a concave crease is the distance to the original surface. So the grown surface
``f = r`` is taken out as a mesh (:func:`adf_addon.export.to_mesh.adf_to_mesh`, OpenVDB's volume to mesh),
its exact signed distance is built into an ADF (:func:`adf_addon.core.build`), and the result is that less
``r``: every concave crease sharper than radius ``r`` and every gap narrower than ``2 r`` is filled with a
fillet of radius ``r``, convex parts are kept (within the builds' error). Like OpenVDB's
``LevelSetFilter::offset`` pair, but on exact distances rather than a PDE.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ParameterError
from .field import Field, finite_number
from .offset import Offset
from .operand import Operand


def round_off(field: Field, radius: float, max_level: int = 8, error: float | None = None,
              progress=None) -> Field:
    """``field`` closed by ``radius``: out by it, then back in by it (see the module docstring).

    Args:
        field: an :class:`.operand.Operand` (its ADF is used as it is) or any field (baked first at ``max_level``).
        radius: the closing radius, mesh units (> 0, below half the object's size).
        max_level, error: the settings of the bake (for a field) and of the grown surface's build, both global
            ADFs (the grown surface is read r away from the original one, and the result r inside the grown one).
        progress: ``progress(phase, fraction)``; may raise to cancel.

    Returns:
        The rounded field (an :class:`.offset.Offset` of the grown surface's ADF, placed like ``field``).

    Raises:
        ParameterError: a bad radius or a field that is not one; EmptyMeshError: nothing at the grown level.
    """
    from ..core import BuildParams, Mesh, build
    from ..export.to_mesh import adf_to_mesh
    from .bake import bake

    if not isinstance(field, Field):
        raise ParameterError(f"round needs a field, got {type(field).__name__}")
    r = finite_number(radius, "round radius")
    size = field.extent()
    if r <= 0:
        raise ParameterError(f"round radius must be positive, got {r:g}")
    if r >= 0.5 * size:
        raise ParameterError(f"round radius {r:g} is not smaller than half the object ({size:.4g} across)")
    report = progress or (lambda phase, fraction: None)
    # The grown surface lies r further out: the ADF's cube must hold it, or its mesh is cut at the cube; and the
    # field must be accurate there, r from the surface, which a surface ADF is not (it keeps 10% of |d| away from
    # its surface). A global operand with the room is used as it is; anything else is baked first, globally, in
    # a cube with room.
    if (isinstance(field, Operand) and field.adf.kind == "global"
            and r / field.scale < float(np.min(np.minimum(*_room(field.adf))))):
        adf, matrix, iso = field.adf, field.matrix, r / field.scale  # the ADF's own units
    else:
        adf = bake(_Padded(field, 2.0 * r), max_level=max_level, error=error, kind="global",
                   progress=lambda phase, f: report(f"round: {phase}", 0.4 * f))
        matrix, iso = np.eye(4), r
    report("round: grown surface", 0.4)
    vertices, faces = adf_to_mesh(adf, iso=iso, adaptivity=0.0)  # no decimation: its distance is the result
    report("round: its distance", 0.6)
    # Global too: the rounded surface lies r inside the grown one, where a surface ADF would be 10% off.
    grown = build(Mesh.from_arrays(vertices, faces),
                  BuildParams(max_level=adf.max_level if max_level is None else max_level, error=error,
                              kind="global"),
                  progress=lambda phase, f: report(f"round: {phase}", 0.6 + 0.4 * f))
    return Rounded(Offset(Operand(grown, matrix, name="grown"), -r), field, r)  # back in: g + r


def _room(adf) -> tuple[np.ndarray, np.ndarray]:
    """How far the surface's box is from the cube's faces, low and high side (mesh units; none when no leaf
    holds the surface: the box is then the cube)."""
    box_lo, box_hi = adf.surface_box
    return box_lo - adf.origin, adf.origin + adf.size - box_hi


class _Padded(Field):
    """``field`` with a box grown by ``pad``: what a bake's cube is made from, so it has room to grow into."""

    def __init__(self, field: Field, pad: float):
        self.field, self.pad = field, float(pad)

    def signed(self, points) -> np.ndarray:
        return self.field.signed(points)

    def bounds(self):
        lo, hi = self.field.bounds()
        return lo - self.pad, hi + self.pad

    def description(self) -> dict:
        return self.field.description()


class Rounded(Field):
    """The rounded field: the grown surface's distance less ``radius``; described as a round of ``source``."""

    def __init__(self, inner: Offset, source: Field, radius: float):
        self.inner, self.source, self.radius = inner, source, float(radius)

    def signed(self, points) -> np.ndarray:
        return self.inner.signed(points)

    def bounds(self):
        return self.source.bounds()

    def description(self) -> dict:
        return {"operation": "round", "radius": self.radius, "operand": self.source.description()}
