"""Exact signed distance from points to a triangle mesh — the one owner of the sign.

Sign convention (used by every other module): **negative inside**, positive
outside, zero on the surface.

Magnitude: the exact Euclidean distance to the nearest triangle, from
libigl's ``AABB.squared_distance`` (float64, parallel inside libigl, both cores
busy). Sign: inside where the generalized winding number from
``FastWindingNumberBVH`` exceeds 0.5 (Jacobson et al. 2013; Barill et al. 2018).
Only the sign of ``w - 0.5`` matters, so the winding number is computed in two
passes: a coarse Barnes-Hut pass (``tol.winding_fast_accuracy``), then, for the
few points it puts within ``tol.winding_recheck_margin`` of 0.5, the *exact*
value — cheaply: the mesh's holes closed by caps make a closed surface, whose
winding number is an integer, so the exact value is the integer nearest to the
estimate plus the caps' exact winding number, less the latter; the caps are a
fan per hole rim, a few triangles (:class:`.winding_bound.Rims`; a closed mesh
has none and its w is the integer itself). The sign is the exact one's wherever
the coarse pass errs by less than the margin (6.6x the worst deviation measured,
on the shared scans and on sliver triangles): it depends on the triangles, not
on the Barnes-Hut tree they were sorted into, which an incremental rebuild
(:mod:`.rebuild`) relies on.
The winding number stays meaningful on open, non-manifold and multi-shell
meshes — a hole is "filled" by the minimal-ish surface where w crosses 0.5 —
which is why it is used instead of pseudonormals (wrong on open scans) or
ray parity (wrong on non-watertight meshes). libigl's own ``signed_distance``
in winding-number mode scales the magnitude by |1 - 2w|, so it is not used.

Sign inheritance: :meth:`SignedDistance.signed_and_margin` also returns each
point's certified *margin* (a lower bound of |w - 1/2|, negative inside) and
takes margins inherited from neighbouring samples, for which it skips the
winding number: :mod:`.winding_bound` bounds how far w moves inside a
triangle-free ball, and :class:`.sample_cache.SampleCache` decides where a
neighbour's sign is certain. :meth:`SignedDistance.signed` never inherits: it
is the reference. ``SignedDistance(mesh, sign_inheritance=False)`` makes the
builder use it everywhere (tests compare both ADFs).

Coordinates are shifted to the mesh's bounding-box centre before they reach
libigl, so meshes far from the origin keep their float64 precision.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from .mesh import Mesh
from .tolerance import tol
from .winding_bound import WindingBound

#: Points per libigl call: bounds the temporary (N, 3) closest-point arrays and
#: gives the progress callback a chance to run (and to cancel).
CHUNK = 262_144



def closest_in_chunks(tree, vertices: np.ndarray, faces: np.ndarray, local_points: np.ndarray):
    """``(distance (N,), face (N,) int64, closest point (N, 3))`` of (N, 3) ``local_points`` against a libigl
    AABB ``tree`` over ``vertices``/``faces`` (triangles or edges), in :data:`CHUNK`-point pieces so libigl's
    temporaries stay bounded. Points and results in the tree's own (local) frame."""
    p = np.ascontiguousarray(local_points, dtype=np.float64).reshape(-1, 3)
    d = np.empty(len(p))
    face = np.empty(len(p), dtype=np.int64)
    q = np.empty((len(p), 3))
    for start in range(0, len(p), CHUNK):
        a, b, c = tree.squared_distance(vertices, faces, p[start : start + CHUNK])
        d[start : start + len(a)] = np.sqrt(a)
        face[start : start + len(a)] = b
        q[start : start + len(a)] = c
    return d, face, q


class SignedDistance:
    """Batch signed-distance oracle for one mesh.

    Build once (``O(F log F)``), query many times. Thread-compatible for reads.

    Args:
        mesh: a validated :class:`Mesh`.
        sign_inheritance: let the builder's sample cache inherit certain signs
            from neighbouring samples instead of computing winding numbers
            (same signs, see :mod:`.winding_bound`); False gives the reference.
    """

    def __init__(self, mesh: Mesh, sign_inheritance: bool = True):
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
        self.sign_inheritance = bool(sign_inheritance)
        #: Net boundary of the mesh and the bound on the winding number's change.
        self.winding_bound = WindingBound(self._v, self._f)
        #: Number of points evaluated so far (for stats).
        self.queries = 0
        #: How many of them needed a winding number (the others inherited a sign).
        self.winding_queries = 0
        #: Seconds spent in libigl so far: "unsigned" (AABB) and "winding" (both passes).
        self.seconds = {"unsigned": 0.0, "winding": 0.0}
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
        return self._winding_two_pass(local_points) > tol.winding_inside

    def _winding_two_pass(self, local_points: np.ndarray) -> np.ndarray:
        """(N,) float64 winding number: coarse, or the exact value where the coarse one is near 0.5.

        Mesh and hole caps together are closed (:class:`.winding_bound.Rims`), so the exact winding number is
        an integer less the caps' exact one: the integer nearest to the coarse estimate plus the caps' value
        (the estimate errs far less than 1/2: 0.061 at most measured).
        """
        w = self._wn.winding_number(local_points, tol.winding_fast_accuracy)
        near = np.flatnonzero(np.abs(w - tol.winding_inside) < tol.winding_recheck_margin)
        if len(near):
            caps = self.winding_bound.cap_winding(local_points[near])
            w[near] = np.rint(w[near] + caps) - caps
        return w

    def signed(
        self,
        points: np.ndarray,
        progress: Callable[[int, int], None] | None = None,
    ) -> np.ndarray:
        """(N,) float64 signed distance of (N, 3) float ``points``; negative inside (the reference).

        ``progress(done, total)`` is called after each chunk; it may raise to
        cancel (the exception propagates unchanged).
        """
        return self.signed_and_margin(points, progress=progress)[0]

    def signed_and_margin(
        self,
        points: np.ndarray,
        inherited: np.ndarray | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Signed distances and certified sign margins of (N, 3) ``points``.

        Args:
            points: (N, 3) float query points (mesh coordinates).
            inherited: (N,) float margins certified from a neighbour (see
                :class:`.sample_cache.SampleCache`): negative inside, positive
                outside, 0 where none; those points get |d| only, their sign
                and margin from here.
            progress: as for :meth:`signed`.

        Returns:
            ``(d, margin)``: (N,) float64 signed distance, negative inside, and
            (N,) float32 margin: a lower bound of |w - 1/2| (the computed value
            less ``tol.winding_error_allowance``, or the inherited one), with
            d's sign (negative inside).
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.empty(len(pts), dtype=np.float64)
        margin = np.zeros(len(pts), dtype=np.float32)
        for start in range(0, len(pts), CHUNK):
            stop = min(start + CHUNK, len(pts))
            q = self._local(pts[start:stop])
            t0 = time.perf_counter()
            d2, _, _ = self._tree.squared_distance(self._v, self._f, q)
            d = np.sqrt(d2)
            t1 = time.perf_counter()
            self.seconds["unsigned"] += t1 - t0
            m = np.zeros(len(q)) if inherited is None else np.array(inherited[start:stop], dtype=np.float64)
            need = np.flatnonzero(m == 0.0)
            if len(need):
                w = self._winding_two_pass(np.ascontiguousarray(q[need]))
                self.seconds["winding"] += time.perf_counter() - t1
                certain = np.maximum(np.abs(w - tol.winding_inside) - tol.winding_error_allowance, 0.0)
                m[need] = np.where(w > tol.winding_inside, -certain, certain)
                # A point whose margin is 0 still has a sign: w's side of 0.5.
                inside_need = w > tol.winding_inside
            inside = m < 0.0
            if len(need):
                inside[need] = inside_need
            out[start:stop] = np.where(inside, -d, d)
            # Stored as float32 rounded towards zero, so it stays a lower bound.
            margin[start:stop] = _toward_zero_float32(m)
            self.winding_queries += len(need)
            if progress is not None:
                progress(stop, len(pts))
        self.queries += len(pts)
        return out, margin

    def _local(self, points: np.ndarray) -> np.ndarray:
        return np.ascontiguousarray(np.asarray(points, dtype=np.float64).reshape(-1, 3) - self.center)


def _toward_zero_float32(x: np.ndarray) -> np.ndarray:
    """float32 copy of float64 ``x`` with each value rounded towards zero."""
    y = x.astype(np.float32)
    up = np.abs(y.astype(np.float64)) > np.abs(x)
    y[up] = np.nextafter(y[up], np.float32(0.0))
    return y
