"""The field protocol every operation returns, and the checks the operations share."""

from __future__ import annotations

import math

import numpy as np

from ..core.errors import ParameterError


class Field:
    """A signed distance-like field: negative inside.

    Every operation here is 1-Lipschitz in its operands' values (a min, max,
    smooth min, absolute value, shift or convex combination), so a combined
    field is never steeper than its steepest operand: as safe for a sphere
    tracer's step and the builder's crossing test as the ADFs it reads.

    Subclasses implement :meth:`signed` and :meth:`bounds`; ``description``
    is the JSON-able record a baked ADF keeps of how it was made.
    """

    def signed(self, points: np.ndarray) -> np.ndarray:
        """(N,) float64 field values at (N, 3) float ``points``."""
        raise NotImplementedError

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo (3,), hi (3,))`` float64: a box that holds the field's zero set (the surface)."""
        raise NotImplementedError

    def description(self) -> dict:
        raise NotImplementedError

    def extent(self) -> float:
        """The largest side of :meth:`bounds` (the object's size, which options are checked against)."""
        lo, hi = self.bounds()
        return float(np.max(hi - lo))


def finite_number(value, name: str) -> float:
    """``value`` as a float, or ParameterError when it is not a finite number."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    return v


def points_array(points) -> np.ndarray:
    """(N, 3) float64 of ``points`` (ParameterError for any other shape)."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim == 1 and p.size == 3:
        p = p.reshape(1, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ParameterError(f"points must be an (N, 3) array, got shape {p.shape}")
    return p
