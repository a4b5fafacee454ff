"""Exact signed distance from points to a triangle mesh — the one owner of the sign.

Sign convention (used by every other module): **negative inside**, positive
outside, zero on the surface.

Magnitude: the exact Euclidean distance to the nearest triangle, from
libigl's ``AABB.squared_distance`` (float64, parallel inside libigl, both cores
busy). Sign: inside where the generalized winding number from
``FastWindingNumberBVH`` exceeds 0.5 (Jacobson et al. 2013; Barill et al. 2018).
Only the sign of ``w - 0.5`` matters, so the winding number is computed in two
passes: a coarse Barnes-Hut pass (``tol.winding_fast_accuracy``), then the
reference accuracy for the few points the coarse pass puts within
``tol.winding_recheck_margin`` of 0.5 — the sign equals the reference's
wherever the coarse pass errs by less than the margin (6.6x the worst deviation
measured, on the shared scans and on sliver triangles).
The winding number stays meaningful on open, non-manifold and multi-shell
meshes — a hole is "filled" by the minimal-ish surface where w crosses 0.5 —
which is why it is used instead of pseudonormals (wrong on open scans) or
ray parity (wrong on non-watertight meshes). libigl's own ``signed_distance``
in winding-number mode scales the magnitude by |1 - 2w|, so it is not used.

Coordinates are shifted to the mesh's bounding-box centre before they reach
libigl, so meshes far from the origin keep their float64 precision.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from .mesh import Mesh
from .tolerance import tol

#: Points per libigl call: bounds the temporary (N, 3) closest-point arrays and
#: gives the progress callback a chance to run (and to cancel).
CHUNK = 262_144


class SignedDistance:
    """Batch signed-distance oracle for one mesh.

    Build once (``O(F log F)``), query many times. Thread-compatible for reads.
    """

    def __init__(self, mesh: Mesh):
        from .libigl import igl_module

        igl = igl_module()  # works without scipy, which the extension does not ship (see .libigl)
        t0 = time.perf_counter()
        self.mesh = mesh
        self.center = mesh.bounds.mean(axis=0)
        self._v = np.ascontiguousarray(mesh.vertices - self.center)
        self._f = mesh.faces
        self._tree = igl.AABB()
        self._tree.init(self._v, self._f)
        self._wn = igl.FastWindingNumberBVH()
        self._wn.init(self._v, self._f)
        #: Number of points evaluated so far (for stats).
        self.queries = 0
        #: Seconds spent building the two trees.
        self.init_seconds = time.perf_counter() - t0

    def unsigned(self, points: np.ndarray) -> np.ndarray:
        """(N,) float64 exact distance to the nearest triangle of (N, 3) ``points``."""
        q = self._local(points)
        d2, _, _ = self._tree.squared_distance(self._v, self._f, q)
        return np.sqrt(d2)

    def winding_number(self, points: np.ndarray) -> np.ndarray:
        """(N,) float64 generalized winding number (about 1 inside, 0 outside), reference accuracy."""
        return self._wn.winding_number(self._local(points), tol.winding_reference_accuracy)

    def inside(self, local_points: np.ndarray) -> np.ndarray:
        """(N,) bool: winding number above ``tol.winding_inside`` at (N, 3) points already in local coordinates.

        Two passes (see the module docstring): coarse everywhere, reference
        accuracy where the coarse value is within the recheck margin of 0.5.
        """
        w = self._wn.winding_number(local_points, tol.winding_fast_accuracy)
        near = np.flatnonzero(np.abs(w - tol.winding_inside) < tol.winding_recheck_margin)
        if len(near):
            w[near] = self._wn.winding_number(
                np.ascontiguousarray(local_points[near]), tol.winding_reference_accuracy
            )
        return w > tol.winding_inside

    def signed(
        self,
        points: np.ndarray,
        progress: Callable[[int, int], None] | None = None,
    ) -> np.ndarray:
        """(N,) float64 signed distance of (N, 3) float ``points``; negative inside.

        ``progress(done, total)`` is called after each chunk; it may raise to
        cancel (the exception propagates unchanged).
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.empty(len(pts), dtype=np.float64)
        for start in range(0, len(pts), CHUNK):
            q = self._local(pts[start : start + CHUNK])
            d2, _, _ = self._tree.squared_distance(self._v, self._f, q)
            d = np.sqrt(d2)
            out[start : start + len(q)] = np.where(self.inside(q), -d, d)
            if progress is not None:
                progress(start + len(q), len(pts))
        self.queries += len(pts)
        return out

    def _local(self, points: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.center)
