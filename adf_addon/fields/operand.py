"""An ADF as a field under a 4x4 transform: the operand of every field operation.

``matrix`` maps the operand's own (object) space into the combined space,
row-major, like Blender's ``matrix_world`` relative to the first operand.
The value at a combined-space point ``p`` is the ADF's reconstruction at
``M⁻¹ p`` times the smallest singular value of ``M``'s linear part: exact
for rigid and uniformly scaled transforms, and a lower bound of the
distance otherwise: the placed field is no steeper than the ADF itself (its
gradient is scaled by at most ``σ_min · 1/σ_min``), so sphere tracing and
the builder stay as safe as on the ADF. Outside
the ADF's cube the reconstruction adds the distance to the cube
(:func:`adf_addon.core.sampling.sample`).
"""

from __future__ import annotations

import numpy as np

from ..core.adf import ADF
from ..core.errors import ParameterError
from ..core.sampling import sample
from .field import Field, points_array

#: A transform whose linear part's singular values are further apart than this ratio is refused:
#: the field would be a very weak lower bound there (steps crawl, bakes refine everywhere).
MAX_ANISOTROPY = 1e3


def as_matrix(matrix) -> np.ndarray:
    """(4, 4) float64 affine matrix (identity for None); ParameterError for a bad or singular one."""
    if matrix is None:
        return np.eye(4)
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape == (16,):
        m = m.reshape(4, 4)
    if m.shape != (4, 4):
        raise ParameterError(f"a transform must be a 4x4 matrix (16 numbers, row-major), got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ParameterError("a transform holds a non-finite number")
    if not np.allclose(m[3], (0.0, 0.0, 0.0, 1.0)):
        raise ParameterError(f"a transform's last row must be 0 0 0 1 (affine), got {m[3].tolist()}")
    s = np.linalg.svd(m[:3, :3], compute_uv=False)
    if s[-1] <= 1e-12 * max(s[0], 1e-300):
        raise ParameterError("a transform is singular (zero scale along some axis)")
    if s[0] / s[-1] > MAX_ANISOTROPY:
        raise ParameterError(f"a transform scales {s[0] / s[-1]:.3g} times more along one axis than another "
                             f"(at most {MAX_ANISOTROPY:g})")
    return m


def placed_box(lo, hi, matrix) -> tuple[np.ndarray, np.ndarray]:
    """``(lo (3,), hi (3,))``: the box around the box ``lo``..``hi`` (3,) once ``matrix`` (4, 4) places it."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    placed = corners @ matrix[:3, :3].T + matrix[:3, 3]
    return placed.min(axis=0), placed.max(axis=0)


class Operand(Field):
    """``adf`` placed by ``matrix`` (operand space -> combined space), named ``name`` in descriptions."""

    def __init__(self, adf: ADF, matrix=None, name: str = "operand"):
        if not isinstance(adf, ADF):
            raise ParameterError(f"operand {name!r} has no ADF (got {type(adf).__name__})")
        self.adf = adf
        self.matrix = as_matrix(matrix)
        self.inverse = np.linalg.inv(self.matrix)
        self.scale = float(np.linalg.svd(self.matrix[:3, :3], compute_uv=False)[-1])
        self.name = str(name)

    def signed(self, points) -> np.ndarray:
        p = points_array(points)
        local = p @ self.inverse[:3, :3].T + self.inverse[:3, 3]
        return sample(self.adf, local) * self.scale

    def bounds(self):
        """The transformed box of the ADF's leaves that can hold its surface (crossing leaves)."""
        return placed_box(*self.adf.surface_box, self.matrix)

    def description(self) -> dict:
        return {"operand": self.name, "max_level": self.adf.max_level, "kind": self.adf.kind,
                "threshold": (self.adf.info or {}).get("threshold"),
                "matrix": None if np.array_equal(self.matrix, np.eye(4)) else self.matrix.tolist()}
