"""Morph between two fields: the linear blend ``(1 - t) a + t b``, ``t`` in [0, 1].

A convex combination is no steeper than the steeper of its fields; at ``t = 0`` it is
``a`` and at ``t = 1`` it is ``b`` exactly. In between it is not a distance
field (it underestimates), which a sphere tracer and the bake take in stride.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ParameterError
from .field import Field, finite_number


class Morph(Field):
    def __init__(self, a: Field, b: Field, t: float):
        self.a, self.b, self.t = a, b, float(t)

    def signed(self, points) -> np.ndarray:
        if self.t == 0.0:
            return self.a.signed(points)
        if self.t == 1.0:
            return self.b.signed(points)
        return (1.0 - self.t) * self.a.signed(points) + self.t * self.b.signed(points)

    def bounds(self):
        (alo, ahi), (blo, bhi) = self.a.bounds(), self.b.bounds()
        return np.minimum(alo, blo), np.maximum(ahi, bhi)

    def description(self) -> dict:
        return {"operation": "morph", "t": self.t, "operands": [self.a.description(), self.b.description()]}


def morph(a: Field, b: Field, t: float) -> Morph:
    """``(1 - t) a + t b``; ParameterError for ``t`` outside [0, 1] or operands that are not fields."""
    for f in (a, b):
        if not isinstance(f, Field):
            raise ParameterError(f"morph needs two fields, got {type(f).__name__}")
    t = finite_number(t, "morph parameter t")
    if not 0.0 <= t <= 1.0:
        raise ParameterError(f"morph parameter t must be within [0, 1], got {t:g}")
    return Morph(a, b, t)
