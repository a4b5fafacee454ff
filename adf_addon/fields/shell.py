"""Hollow a field to a wall of a given thickness: inward, outward or centred on the surface.

With ``f`` the field and ``t`` the thickness, the wall is
``inward: max(f, -f - t)`` (the solid's outer skin ``t`` deep),
``outward: max(-f, f - t)`` (a skin ``t`` thick around it),
``centred: |f| - t/2``. Each is a max or absolute value of shifts of ``f``,
so no steeper than ``f``.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ParameterError
from .field import Field, finite_number

SIDES = ("inward", "outward", "centred")


class Shell(Field):
    def __init__(self, field: Field, thickness: float, side: str):
        self.field, self.thickness, self.side = field, float(thickness), side

    def signed(self, points) -> np.ndarray:
        f, t = self.field.signed(points), self.thickness
        if self.side == "inward":
            return np.maximum(f, -f - t)
        if self.side == "outward":
            return np.maximum(-f, f - t)
        return np.abs(f) - 0.5 * t

    def bounds(self):
        lo, hi = self.field.bounds()
        grow = {"inward": 0.0, "outward": self.thickness, "centred": 0.5 * self.thickness}[self.side]
        return lo - grow, hi + grow

    def description(self) -> dict:
        return {"operation": "shell", "thickness": self.thickness, "side": self.side,
                "operand": self.field.description()}


def shell(field: Field, thickness: float, side: str = "inward") -> Shell:
    """A wall ``thickness`` thick along ``field``'s surface (``side``: inward, outward or centred).

    Raises:
        ParameterError: a zero, negative or non-finite thickness, one as large as the object, or an unknown side.
    """
    if not isinstance(field, Field):
        raise ParameterError(f"shell needs a field, got {type(field).__name__}")
    if side not in SIDES:
        raise ParameterError(f"unknown shell side {side!r}: use one of {', '.join(SIDES)}")
    t = finite_number(thickness, "shell thickness")
    if t <= 0:
        raise ParameterError(f"shell thickness must be positive, got {t:g}")
    size = field.extent()
    if t >= size:
        raise ParameterError(f"shell thickness {t:g} is not smaller than the object ({size:.4g} across)")
    return Shell(field, t, side)
