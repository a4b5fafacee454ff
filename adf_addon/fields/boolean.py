"""Boolean union, intersection and difference of two or more fields, sharp or smooth (a fillet along the seam).

Sharp: ``min`` (union), ``max`` (intersection), ``max(a, -b)`` (difference,
``a`` minus every later operand), folded left over the operands. Smooth,
with a blend radius ``r > 0``: the quadratic smooth minimum
``smin(a, b) = min(a, b) - r/4 · h²``, ``h = max(r - |a - b|, 0) / r``
(and ``smax(a, b) = -smin(-a, -b)``). Its gradient is a convex combination
of the operands' gradients, so it is no steeper than they are; it equals the sharp
result wherever the operands differ by at least ``r``, and the fillet it adds
along a seam is at most ``r/4`` deep. Like Blender's *SDF Grid Boolean* and
*SDF Fillet*, on fields rather than grids.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ParameterError
from .field import Field, finite_number, points_array

OPERATIONS = ("union", "intersection", "difference")


def smooth_min(a: np.ndarray, b: np.ndarray, radius: float) -> np.ndarray:
    """(N,) quadratic smooth minimum of ``a`` and ``b`` with blend ``radius`` (> 0; the plain min at 0)."""
    if radius <= 0.0:
        return np.minimum(a, b)
    h = np.maximum(radius - np.abs(a - b), 0.0) / radius
    return np.minimum(a, b) - 0.25 * radius * h * h


class Combined(Field):
    """The boolean ``operation`` of ``fields`` with blend ``radius`` (see the module docstring)."""

    def __init__(self, operation: str, fields: list, radius: float):
        self.operation, self.fields, self.radius = operation, list(fields), float(radius)

    def signed(self, points) -> np.ndarray:
        p = points_array(points)
        out = self.fields[0].signed(p)
        r = self.radius
        for f in self.fields[1:]:
            v = f.signed(p)
            if self.operation == "union":
                out = smooth_min(out, v, r)
            elif self.operation == "intersection":
                out = -smooth_min(-out, -v, r)
            else:
                out = -smooth_min(-out, v, r)  # max(out, -v), smoothly
        return out

    def bounds(self):
        boxes = [f.bounds() for f in self.fields]
        grow = self.radius  # a fillet reaches at most this far past the sharp result's box
        if self.operation == "union":
            lo = np.min([b[0] for b in boxes], axis=0)
            hi = np.max([b[1] for b in boxes], axis=0)
        elif self.operation == "intersection":
            lo = np.max([b[0] for b in boxes], axis=0)
            hi = np.min([b[1] for b in boxes], axis=0)
            if np.any(hi < lo):  # empty: keep a degenerate box at the first operand's, the bake then finds nothing
                lo, hi = boxes[0]
        else:
            lo, hi = boxes[0]
        return lo - grow, hi + grow

    def description(self) -> dict:
        return {"operation": self.operation, "blend": self.radius,
                "operands": [f.description() for f in self.fields]}


def combine(operation: str, fields, blend: float = 0.0) -> Combined:
    """Union, intersection or difference (``a`` minus the rest) of two or more fields.

    Args:
        operation: ``"union"``, ``"intersection"`` or ``"difference"``.
        fields: two or more :class:`.field.Field` (:class:`.operand.Operand` for ADFs).
        blend: blend radius in combined-space units; 0 sharp, > 0 smooth (a fillet along the seams).
            Must be below the smallest operand's size (a blend larger than the object melts it away).

    Raises:
        ParameterError: an unknown operation, fewer than two operands, a negative, non-finite or too
            large blend.
    """
    if operation not in OPERATIONS:
        raise ParameterError(f"unknown operation {operation!r}: use one of {', '.join(OPERATIONS)}")
    fields = list(fields)
    if len(fields) < 2:
        raise ParameterError(f"{operation} needs two or more operands, got {len(fields)}")
    for f in fields:
        if not isinstance(f, Field):
            raise ParameterError(f"an operand of {operation} is not a field (got {type(f).__name__})")
    radius = finite_number(blend, "blend radius")
    if radius < 0:
        raise ParameterError(f"blend radius must be 0 (sharp) or positive, got {radius:g}")
    smallest = min(f.extent() for f in fields)
    if radius >= smallest:
        raise ParameterError(f"blend radius {radius:g} is not smaller than the smallest operand "
                             f"({smallest:.4g} across): the blend would melt it away")
    return Combined(operation, fields, radius)
