"""Offset a field: grow (distance > 0) or shrink (< 0) its surface, ``f - distance``.

Exact outside the surface for growing and inside for shrinking (the offset
of a distance field is a distance field on that side), no steeper than ``f``;
like Blender's *SDF Grid Offset*.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ParameterError
from .field import Field, finite_number


class Offset(Field):
    def __init__(self, field: Field, distance: float):
        self.field, self.distance = field, float(distance)

    def signed(self, points) -> np.ndarray:
        return self.field.signed(points) - self.distance

    def bounds(self):
        lo, hi = self.field.bounds()
        grow = max(self.distance, 0.0)
        return lo - grow, hi + grow

    def description(self) -> dict:
        return {"operation": "offset", "distance": self.distance, "operand": self.field.description()}


def offset(field: Field, distance: float) -> Offset:
    """``field`` grown by ``distance`` (negative shrinks); ParameterError when it shrinks the object away."""
    if not isinstance(field, Field):
        raise ParameterError(f"offset needs a field, got {type(field).__name__}")
    d = finite_number(distance, "offset distance")
    size = field.extent()
    if d <= -0.5 * size:
        raise ParameterError(f"offset {d:g} shrinks the object ({size:.4g} across) to nothing")
    return Offset(field, d)
