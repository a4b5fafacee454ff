"""How far the generalized winding number can move inside a triangle-free ball.

The sign of a sample is ``w > 1/2`` (:mod:`.distance`). A new sample p close to
a known sample q whose ball ``B(q, R)``, ``R = |d(q)|``, holds p is free of
triangles, so w is harmonic (smooth) along the segment qp. How much can it change
there? A Harnack inequality would need a one-sided bound of w on the ball, and
an open triangle soup gives none a priori (stacked layers push w anywhere). The
winding number's *gradient* has an exact form instead — the Biot–Savart law:

* one triangle's solid angle Ω_T is the magnetic scalar potential of a unit
  current around its edges, ``∇Ω_T(p) = ∮_∂T (x - p) × dx / |x - p|^3`` (up
  to the orientation's sign), so ``|∇Ω_T(p)| ≤ ∮_∂T |dx| / |x - p|^2``;
* summed over the mesh, an edge used once in each direction by two triangles
  cancels exactly (vertices compared by position, so seams of split
  patches cancel too); what remains is the *net boundary* ∂S: every undirected
  edge with weight ``|#(a→b) − #(b→a)|`` (hole rims 1, non-manifold or
  inconsistently oriented edges up to their multiplicity); a closed,
  consistently oriented mesh has none;
* with ``w = ΣΩ_T / 4π`` and ``Lb`` the weighted length of ∂S:
  ``|∇w(x)| ≤ Lb / (4π dist(x, ∂S)^2)``.

Along ``x(t) = q + t u``, ``0 ≤ t ≤ r = |p − q| < R``: the segment stays in the
open ball, so it crosses no triangle and w has no jump; ``dist(x, ∂S) ≥ D − t``
with ``D = max(R, dist(q, ∂S))`` (every edge of ∂S lies on the mesh, so
``dist(q, ∂S) ≥ R``). Integrating,

    |w(p) − w(q)| ≤ ∫_0^r Lb / (4π (D − t)^2) dt = Lb r / (4π D (D − r)).

The builder inherits q's sign at p when q's certified margin (how far w(q) is
from 1/2, less the allowance for libigl's Barnes–Hut error) exceeds this bound
plus the same allowance (see :class:`.sample_cache.SampleCache`). For a closed
mesh ``Lb = 0`` and this is the ball argument (``|p − q| < |d(q)|`` ⇒ same sign).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

#: Upper bound of |w(p) - w(q)| where the ball argument does not apply (p outside the ball).
UNBOUNDED = np.inf


def _weld_ids(vertices: np.ndarray) -> np.ndarray:
    """(V,) int64: the same id for vertices at the same position (ids ascending in lexicographic order).

    ``np.unique(vertices, axis=0, return_inverse=True)`` without its row-as-bytes sort: one lexsort of
    the three columns (-0.0 and 0.0 are one position, as they compare equal).
    """
    if not len(vertices):
        return np.zeros(0, dtype=np.int64)
    order = np.lexsort((vertices[:, 2], vertices[:, 1], vertices[:, 0]))
    sorted_v = vertices[order]
    new = np.ones(len(order), dtype=bool)
    new[1:] = np.any(sorted_v[1:] != sorted_v[:-1], axis=1)
    weld = np.empty(len(order), dtype=np.int64)
    weld[order] = np.cumsum(new) - 1
    return weld


@dataclass(frozen=True)
class Rims:
    """A mesh's holes closed by caps (:attr:`WindingBound.rims`).

    Attributes:
        centres: (C, 3) float64 each rim's vertex centroid, the apex of its fan; ``radii`` (C,) a ball around
            it holding the rim; ``areas`` (C,) the fan's area (weighted by the edges' multiplicity).
        cap_vertices: (3K, 3) float64 and ``cap_faces`` (K, 3) int64: the fans' triangles, oriented so that
            mesh and caps are closed (outside every rim's ball a cap's winding number is at most
            area / (4π gap²): the mesh's winding number is that close to an integer there).
    """

    centres: np.ndarray
    radii: np.ndarray
    areas: np.ndarray
    cap_vertices: np.ndarray
    cap_faces: np.ndarray

    @property
    def count(self) -> int:
        return len(self.centres)

    def integer_distance_bound(self, centre: np.ndarray, half_diag: float, eps: float) -> np.ndarray:
        """(m,) bound of how far the mesh's winding number is from an integer in boxes (centres (m, 3), half
        diagonal): Σ area / (4π gap²), gap from the box to each rim's ball (inf where a box reaches one)."""
        bound = np.zeros(len(centre))
        for start in range(0, self.count, 256):  # (m, 256) temporaries at most
            gap = (np.linalg.norm(centre[:, None, :] - self.centres[None, start:start + 256], axis=2)
                   - half_diag - self.radii[None, start:start + 256] - eps)
            with np.errstate(divide="ignore", invalid="ignore"):
                bound += np.where(gap > 0.0, self.areas[None, start:start + 256] / (4.0 * np.pi * gap**2),
                                  np.inf).sum(axis=1)
        return bound


#: A rim vertex lies on the segment of its neighbours when the triangle they make has at most this area
#: relative to the segment's squared length (rounding, not geometry: a subdivided edge's midpoints are
#: about 1e-16 off).
COLLINEAR = 1e-12


def _merge_collinear(v: np.ndarray, start: np.ndarray, stop: np.ndarray, rim: np.ndarray):
    """``(start, stop, rim)`` of directed rim edges (K,) with each run of collinear edges made one edge.

    A cap's fan triangles over a straight run u → m → w are coplanar and together the triangle over
    u → w, so they have the same winding number (up to the sliver a rounded midpoint makes, of relative
    area :data:`COLLINEAR`; a jump of 1 across it is an integer, which :meth:`WindingBound.cap_winding`'s
    caller discards). A mesh subdivided by midpoints has 2^k collinear edges per original rim edge: the
    caps' cost per point falls by that. Only a vertex that starts exactly one edge and ends exactly one
    is merged through.
    """
    n = len(v)
    out_count = np.bincount(start, minlength=n)
    in_count = np.bincount(stop, minlength=n)
    out_edge = np.full(n, -1, dtype=np.int64)
    in_edge = np.full(n, -1, dtype=np.int64)
    out_edge[start] = np.arange(len(start))
    in_edge[stop] = np.arange(len(stop))
    candidate = np.flatnonzero((out_count == 1) & (in_count == 1))
    u, w = start[in_edge[candidate]], stop[out_edge[candidate]]
    ok = rim[in_edge[candidate]] == rim[out_edge[candidate]]
    a, m, b = v[u], v[candidate], v[w]
    chord = b - a
    length2 = (chord * chord).sum(axis=1)
    area2 = np.linalg.norm(np.cross(m - a, chord), axis=1)
    ok &= (area2 <= COLLINEAR * length2) & (((m - a) * chord).sum(axis=1) > 0.0) & (((b - m) * chord).sum(axis=1) > 0.0)
    through = np.zeros(n, dtype=bool)
    through[candidate[ok]] = True
    if not through.any():
        return start, stop, rim
    # Follow each edge's end through merged vertices to the first kept one (pointer jumping).
    ahead = np.arange(n)
    ahead[through] = stop[out_edge[through]]
    for _ in range(64):
        nxt = ahead[ahead]
        if np.array_equal(nxt, ahead):
            break
        ahead = nxt
    else:
        return start, stop, rim  # a loop of merged vertices only: not a rim (kept as it is)
    head = ~through[start]
    return start[head], ahead[stop[head]], rim[head]


def fan_areas(apex: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(E,) areas of the triangles (apex, a_i, b_i); ``apex`` (3,) or (E, 3), ``a`` and ``b`` (E, 3)."""
    return 0.5 * np.linalg.norm(np.cross(a - apex, b - apex), axis=1)


class WindingBound:
    """Net boundary ∂S of a triangle mesh and the change bound of its winding number.

    Args:
        vertices: (V, 3) float64, in the same (local) frame as the query points.
        faces: (F, 3) int64 triangle indices.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray):
        from .libigl import igl_module

        igl = igl_module()  # no scipy in the extension (see core/libigl.py)

        self._v = vertices
        # The integrand depends on positions only: coincident vertices (UV seams,
        # split patches) are one point, so their opposite edges cancel too.
        weld = _weld_ids(vertices)
        welded = weld[faces]
        a = welded.reshape(-1)
        b = welded[:, [1, 2, 0]].reshape(-1)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        key = lo * np.int64(len(vertices)) + hi
        unique, inverse = np.unique(key, return_inverse=True)
        net = np.bincount(inverse.ravel(), weights=np.where(a < b, 1.0, -1.0), minlength=len(unique))
        keep = np.abs(net) > 0.5
        # Welded ids back to a vertex at that position.
        representative = np.empty(int(weld.max()) + 1, dtype=np.int64)
        representative[weld] = np.arange(len(weld))
        edges = representative[np.stack([unique[keep] // len(vertices), unique[keep] % len(vertices)], axis=1)]
        #: (E, 2) int64 undirected edges of the net boundary and (E,) float64 their weights |net multiplicity|.
        self.edges = edges
        self.weights = np.abs(net[keep])
        self._net = net[keep]  # > 0: the mesh runs edges[:, 0] → edges[:, 1] more often than back
        lengths = np.linalg.norm(vertices[edges[:, 0]] - vertices[edges[:, 1]], axis=1)
        #: Weighted length Lb of the net boundary (0 for a closed, consistently oriented mesh).
        self.length = float((self.weights * lengths).sum())
        self._tree = None
        if len(edges):
            self._tree = igl.AABB()
            self._tree.init(vertices, edges)

    def boundary_distance(self, local_points: np.ndarray) -> np.ndarray:
        """(N,) float64 distance from (N, 3) local points to the net boundary (inf if it is empty)."""
        if self._tree is None:
            return np.full(len(local_points), np.inf)
        d2, _, _ = self._tree.squared_distance(self._v, self.edges, np.ascontiguousarray(local_points))
        return np.sqrt(d2)

    def change_bound(
        self, radius: np.ndarray, r: np.ndarray, boundary_distance: np.ndarray | None = None
    ) -> np.ndarray:
        """(N,) upper bound of |w(p) − w(q)| for |p − q| ≤ r, where ``radius`` = |d(q)|.

        ``boundary_distance`` is dist(q, ∂S) if known (tighter), else ``radius``
        stands in for it (a valid lower bound). :data:`UNBOUNDED` where ``r ≥ radius``.
        """
        radius = np.asarray(radius, dtype=np.float64)
        r = np.asarray(r, dtype=np.float64)
        D = radius if boundary_distance is None else np.maximum(radius, boundary_distance)
        inside_ball = r < radius
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = self.length * r / (4.0 * np.pi * D * (D - r))
        if self.length == 0.0:
            bound = np.zeros_like(r)
        return np.where(inside_ball, bound, UNBOUNDED)

    def certified_radius(self, radius: np.ndarray, strength: np.ndarray, boundary_distance: np.ndarray | None = None):
        """(N,) the largest r with ``strength - change_bound(radius, r) ≥ 0``, capped at ``radius``.

        Solving ``Lb r / (4π D (D - r)) = A`` for r: ``r* = 4π A D² / (Lb + 4π A D)``
        (A = ``strength`` ≥ 0, D as in :meth:`change_bound`); the bound holds
        only inside the ball, so the result is ``min(radius, r*)`` (use it with
        a strict ``r <`` test). 0 where ``strength ≤ 0``.
        """
        radius = np.asarray(radius, dtype=np.float64)
        a = np.maximum(np.asarray(strength, dtype=np.float64), 0.0)
        if self.length == 0.0:
            return np.where(a > 0.0, radius, 0.0)
        D = radius if boundary_distance is None else np.maximum(radius, boundary_distance)
        k = 4.0 * np.pi * a * D
        return np.minimum(radius, k * D / (self.length + k))

    @cached_property
    def rims(self) -> Rims:
        """The connected rims of the net boundary, each closed by a fan from its vertex centroid (:class:`Rims`)."""
        from .components import connected_labels

        if self.length == 0.0:
            return Rims(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3), np.int64))
        edges, v = self.edges, self._v
        label = connected_labels(len(v), edges[:, 0], edges[:, 1])[edges[:, 0]]
        ids, rim = np.unique(label, return_inverse=True)
        ends = v[edges]  # (E, 2, 3)
        count = np.bincount(rim, minlength=len(ids)).astype(np.float64)
        centres = np.stack([np.bincount(rim, weights=ends[:, :, k].mean(axis=1), minlength=len(ids))
                            for k in range(3)], axis=1) / count[:, None]
        radii = np.zeros(len(ids))
        np.maximum.at(radii, rim, np.linalg.norm(ends - centres[rim][:, None, :], axis=2).max(axis=1))
        apex = centres[rim]
        areas = np.bincount(rim, weights=self.weights * fan_areas(apex, ends[:, 0], ends[:, 1]), minlength=len(ids))
        # The fan triangle of a net edge s → t (the mesh's direction) is (apex, t, s), once per unit of
        # multiplicity: the caps' boundary is minus the mesh's, so mesh and caps together are closed.
        times = np.rint(self.weights).astype(np.int64)
        start = np.where(self._net > 0, edges[:, 0], edges[:, 1])
        stop = np.where(self._net > 0, edges[:, 1], edges[:, 0])
        start, stop, rim = np.repeat(start, times), np.repeat(stop, times), np.repeat(rim, times)
        start, stop, rim = _merge_collinear(v, start, stop, rim)
        tri = np.stack([centres[rim], v[stop], v[start]], axis=1)
        return Rims(centres, radii, areas, np.ascontiguousarray(tri.reshape(-1, 3)),
                    np.arange(3 * len(tri), dtype=np.int64).reshape(-1, 3))

    def cap_winding(self, points: np.ndarray) -> np.ndarray:
        """(N,) float64 exact winding number of the rims' caps at (N, 3) points (this bound's frame).

        Mesh and caps together are closed, so the mesh's winding number is an integer minus this: with
        any estimate of it within 1/2, the exact value follows from the few cap triangles alone.
        """
        rims = self.rims
        if not len(rims.cap_faces) or not len(points):
            return np.zeros(len(points))
        from .libigl import igl_module

        return np.asarray(igl_module().winding_number(rims.cap_vertices, rims.cap_faces, np.ascontiguousarray(points)),
                          dtype=np.float64).reshape(-1)
