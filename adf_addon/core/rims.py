"""Rims: where a sheet ends, its outline held to the threshold, not to a cell.

A sheet's shell (:mod:`.sheets`) is ``d_sheet - T``. Over the sheet, ``d_sheet``
is the distance to its plane; beside its rim it is the distance to the
*boundary curve*. Corner samples alone place that end only to within a cell
(the interpolant between a corner over the sheet, ``-T``, and one beyond the
rim, ``r - T``, crosses zero next to the inner corner), and a coarse cell
whose 19 test points miss a narrow arm of the sheet loses the arm outright.
Two things fix it:

* **Rule** (:class:`RimReach`, used by :mod:`.build`): a cell whose box
  holds a rim (within ``T`` of one of the sheet's boundary edges) splits down
  to its level ceiling, like a crossing cell that misses the threshold. The
  rim is a curve, so this costs a few cells per finest cell of rim length.
* **Channel** (:func:`rim_channels`): every leaf within 2 cells of a rim that
  the sheet passes through stores, per corner, three more values — ``x``, the
  signed distance to its sheet's plane, and ``e1``, ``e2``, the signed
  distances *in that plane* to the lines of the outline's nearest edge and of
  its neighbour at a shared vertex (negative over the sheet) — and
  reconstructs ``min(plain, sqrt(x^2 + max(e, 0)^2) - T)`` with
  ``e = max(e1, e2)`` (``min`` at a concave vertex), all interpolated
  trilinearly (:func:`.sampling.rim_field`). The lines are linear, which
  trilinear interpolation reproduces exactly, so straight rims and polygon
  corners are where they are; a curved rim costs the interpolation error of
  ``e`` (measured in ``docs/benchmarks/sheet-outlines.md``). The tracer draws a
  rim leaf's sheet itself where no closed part reaches it.

Rim leaves are *not* sheet leaves (side masks): a leaf is one or the other.

The boundary edges are the edges of sheet triangles used by no other triangle
of the mesh (an edge a sheet shares with a closed part is a junction, not a
rim). Stored: ``adf.rim_leaf`` (R,) int32 ascending leaf indices,
``adf.rim_value`` (R, 24) float32 (``x``, ``e1``, ``e2`` at corners 0..7; the
outline channel is ``e = max(e1, e2)``, or ``min`` at a concave vertex) and
``adf.rim_code`` (R,) uint8 (bit 0 *mixed*: a closed part reaches the leaf and
its field keeps the plain term; bit 1 *concave*).
"""

from __future__ import annotations

import numpy as np

from . import lattice
from .adf import CONCAVE, MIXED, RIM_VALUES
from .distance import closest_in_chunks

#: A candidate leaf holds a rim when it is reproduced within this fraction of its edge at its centre
#: and face centres (the exact distance to the sheet against the reconstruction). A leaf holding two
#: sheets, a fold or a sheet much smaller than itself is not, and keeps today's plain field there.
RIM_TOLERANCE = 0.3
#: Rim leaves are the leaves within this many finest cells (plus the shell's half thickness) of a rim, not only
#: those holding it. The tracer draws a rim leaf's sheet without its hit tolerance, and a plain leaf's sheet is
#: a slab T + eps thick: seen from an elevation a above the sheet, the slab of the last plain leaf before the rim
#: would hide rays passing over the rim for (T + eps) / tan(a) cells (1.4 cells at 3°).
RIM_BAND_CELLS = 2.0
#: A rim leaf's box must reach within T + this many finest cells of its sheet's plane (the hit tolerance's
#: 0.05 cell, and float32 slack).
SLAB_CELLS = 0.1
#: Local points checked per candidate leaf: its centre and its 6 face centres.
_CHECK_T = np.array([[0.5, 0.5, 0.5], [0.0, 0.5, 0.5], [1.0, 0.5, 0.5], [0.5, 0.0, 0.5],
                     [0.5, 1.0, 0.5], [0.5, 0.5, 0.0], [0.5, 0.5, 1.0]])


def rim_edges(faces: np.ndarray, sheet_faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(edges (E, 2) int64, triangle (E,) int64)``: the sheets' boundary edges and the sheet triangle of each.

    Args:
        faces: (F, 3) int triangles of the whole mesh.
        sheet_faces: (F,) bool, True for a sheet triangle (:class:`.sheets.Sheets`).
    """
    f = np.asarray(faces, dtype=np.int64)
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    owner = np.tile(np.arange(len(f), dtype=np.int64), 3)
    # One int64 key per edge: a 1-D unique sorts numbers, where ``unique(axis=0)`` sorts rows as bytes
    # (4.5 s against 0.3 s on 3.3 M edges, measured on the bunny subdivided twice).
    key = e[:, 0] * np.int64(max(int(f.max(initial=0)) + 1, 1)) + e[:, 1]
    _, inverse, counts = np.unique(key, return_inverse=True, return_counts=True)
    once = (counts[inverse] == 1) & np.asarray(sheet_faces, dtype=bool)[owner]
    return e[once], owner[once]


class RimReach:
    """The sheets' boundary edges of one field, with a tree for distances to them (mesh units).

    Built from a :class:`.sheets.SheetField` (its local frame: ``field.center``). ``count`` is 0 when the
    sheets have no rim (a closed sheet, or sheets all joined to closed parts).
    """

    def __init__(self, field):
        from .libigl import igl_module

        self.field = field
        self.edges, self.triangle = rim_edges(field._f, field.sheets.faces)
        self.count = int(len(self.edges))
        self._v = field._v
        self.center = field.center
        if self.count:
            self._tree = igl_module().AABB()
            self._tree.init(self._v, self.edges)
            seg = self._v[self.edges]
            self.lo = seg.min(axis=1).min(axis=0) + self.center
            self.hi = seg.max(axis=1).max(axis=0) + self.center

    def neighbour(self, edge: np.ndarray, vertex: np.ndarray) -> np.ndarray:
        """(k,) int64 the other boundary edge at ``vertex`` of each ``edge`` (-1 where there is none, or several)."""
        if "_at_vertex" not in self.__dict__:
            ends = self.edges.ravel()
            order = np.argsort(ends, kind="stable")
            self._at_vertex = (ends[order], order // 2)
        ends, owner = self._at_vertex
        lo = np.searchsorted(ends, vertex, side="left")
        hi = np.searchsorted(ends, vertex, side="right")
        out = np.full(len(edge), -1, dtype=np.int64)
        two = (hi - lo) == 2  # a manifold boundary vertex: this edge and one other
        first, second = owner[np.minimum(lo, len(owner) - 1)], owner[np.minimum(lo + 1, len(owner) - 1)]
        out[two] = np.where(first[two] == edge[two], second[two], first[two])
        return out

    def segment_distance(self, points: np.ndarray, edge: np.ndarray) -> np.ndarray:
        """(k,) distance of (k, 3) mesh-space points to boundary edge ``edge`` (k,) each."""
        a = self._v[self.edges[edge, 0]] + self.center
        b = self._v[self.edges[edge, 1]] + self.center
        ab = b - a
        t = np.clip(np.einsum("kx,kx->k", points - a, ab) / np.maximum(np.einsum("kx,kx->k", ab, ab), 1e-300), 0, 1)
        return np.linalg.norm(points - (a + t[:, None] * ab), axis=1)

    def solid_distance(self, points: np.ndarray) -> np.ndarray:
        """(N,) distance of (N, 3) mesh-space points to the mesh's triangles that are not sheets (inf: none)."""
        from .libigl import igl_module

        if "_solid" not in self.__dict__:
            faces = np.ascontiguousarray(self.field._f[~self.field.sheets.faces])
            tree = None
            if len(faces):
                tree = igl_module().AABB()
                tree.init(self._v, faces)
            self._solid = (tree, faces)
        tree, faces = self._solid
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if tree is None:
            return np.full(len(p), np.inf)
        return closest_in_chunks(tree, self._v, faces, p - self.center)[0]

    def closest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(distance (N,), edge (N,) int64, closest point (N, 3))`` of (N, 3) mesh-space ``points``."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        d, edge, q = closest_in_chunks(self._tree, self._v, self.edges, p - self.center)
        return d, edge, q + self.center

    def near_boxes(self, lo: np.ndarray, span: np.ndarray, reach: float) -> np.ndarray:
        """(n,) bool: do the boxes ``[lo, lo + span]`` ((n, 3), (n,)) hold a point within ``reach`` of a rim?"""
        n = len(lo)
        out = np.zeros(n, dtype=bool)
        if not self.count or not n:
            return out
        hi = lo + span[:, None]
        # Boxes far from the rims' bounding box cannot (most of a mesh's cells: no tree query).
        gap = np.maximum(np.maximum(self.lo - hi, lo - self.hi), 0.0)
        half = 0.5 * np.sqrt(3.0) * span
        cand = np.flatnonzero(np.sqrt((gap**2).sum(axis=1)) <= reach)
        if len(cand):
            d, _, _ = self.closest(lo[cand] + 0.5 * span[cand, None])
            out[cand] = d <= half[cand] + reach
        return out


def rim_reach(field) -> RimReach | None:
    """The :class:`RimReach` of a :class:`.sheets.SheetField` (memoised on it); None for any other field or
    sheets without a rim."""
    if not hasattr(field, "sheets") or field.sheets is None:
        return None
    if "_rim_reach" not in field.__dict__:
        field.__dict__["_rim_reach"] = RimReach(field)
    reach = field.__dict__["_rim_reach"]
    return reach if reach.count else None


def _plane_and_outline(reach: RimReach, field, points: np.ndarray, normal: np.ndarray, anchor: np.ndarray):
    """``(x, e)`` (N,) of (N, 3) points against each one's plane (``normal`` (N, 3) unit, through ``anchor``):
    the signed distance to the plane, and the signed in-plane distance of the point's projection to the
    outline (negative where the projection lies on the sheet)."""
    x = np.einsum("nk,nk->n", points - anchor, normal)
    foot = points - x[:, None] * normal
    r, _, _ = reach.closest(foot)
    on_sheet = field.sheet_distance(foot) < 0.5 * r
    return x, np.where(on_sheet, -r, r)


def _edge_lines(reach: RimReach, edge: np.ndarray, normal: np.ndarray):
    """``(point (K, 3), outward (K, 3))`` of boundary edges: a point of each edge's line (mesh space) and its
    unit in-plane normal pointing away from its sheet triangle, within the plane of ``normal`` (K, 3)."""
    v = reach._v
    p, q = v[reach.edges[edge, 0]], v[reach.edges[edge, 1]]
    tri = reach.field._f[reach.triangle[edge]]
    third = v[tri].sum(axis=1) - p - q  # the triangle's vertex off the edge
    m = np.cross(q - p, normal)
    m -= np.einsum("kx,kx->k", m, normal)[:, None] * normal
    m /= np.maximum(np.linalg.norm(m, axis=1), 1e-300)[:, None]
    m *= np.where(np.einsum("kx,kx->k", third - p, m) > 0, -1.0, 1.0)[:, None]
    return p + reach.center, m


def _outline_corners(reach: RimReach, field, s: np.ndarray, centre: np.ndarray, corners: np.ndarray,
                     edge: np.ndarray, normal: np.ndarray, anchor: np.ndarray, band: float):
    """``(x (k, 8), e1 (k, 8), e2 (k, 8), concave (k,) bool)``: the plane and outline channels of k leaves.

    The outline near a leaf is the line of its nearest boundary edge, and where one edge next to it at a shared
    vertex also comes within the leaf's reach, that edge's line too: ``e = max(e1, e2)`` at a convex vertex,
    ``min`` at a concave one, so a polygon's corner is held exactly (an interpolated distance would round it
    off by a fraction of a cell). Where both neighbours reach the leaf (edges shorter than a cell) ``e1 = e2``
    is the exact in-plane distance to the outline instead.
    """
    k = len(edge)
    x = np.einsum("knx,kx->kn", corners - anchor[:, None], normal)
    foot = corners - x[..., None] * normal[:, None]
    p1, m1 = _edge_lines(reach, edge, normal)
    e1 = np.einsum("knx,kx->kn", foot - p1[:, None], m1)
    reach_r = 0.5 * np.sqrt(3.0) * s + band
    ends = reach.edges[edge]  # (k, 2) vertex ids
    other = np.full((k, 2), -1, dtype=np.int64)
    near = np.zeros((k, 2), dtype=bool)
    for side in range(2):
        other[:, side] = reach.neighbour(edge, ends[:, side])
        has = other[:, side] >= 0
        if has.any():
            near[has, side] = reach.segment_distance(centre[has], other[has, side]) <= reach_r[has]
    corner = near.sum(axis=1) == 1
    e2 = e1.copy()
    concave = np.zeros(k, dtype=bool)
    idx = np.flatnonzero(corner)
    if len(idx):
        side = np.where(near[idx, 0], 0, 1)
        nb = other[idx, side]
        p2, m2 = _edge_lines(reach, nb, normal[idx])
        e2[idx] = np.einsum("knx,kx->kn", foot[idx] - p2[:, None], m2)
        shared = ends[idx, side]
        nb_ends = reach.edges[nb]
        far = np.where(nb_ends[:, 0] == shared, nb_ends[:, 1], nb_ends[:, 0])
        # Convex where the next edge turns to the inside of the first one's line.
        concave[idx] = np.einsum("kx,kx->k", reach._v[far] - reach._v[shared], m1[idx]) > 0
    complex_ = np.flatnonzero(near.all(axis=1))
    if len(complex_):
        _, e_exact = _plane_and_outline(reach, field, corners[complex_].reshape(-1, 3),
                                        np.repeat(normal[complex_], 8, axis=0), np.repeat(anchor[complex_], 8, axis=0))
        e1[complex_] = e2[complex_] = e_exact.reshape(-1, 8)
    return x, e1, e2, concave


def rim_channels(adf, field) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rim_leaf (R,) int32, rim_value (R, 24) float32, rim_code (R,) uint8)``: the leaves of ``adf`` that
    hold a rim.

    A candidate is a leaf within ``T`` (the shell's half thickness) + :data:`RIM_BAND_CELLS` + its half diagonal
    of a boundary edge.
    Its plane is the plane of the sheet triangle of the edge nearest its centre; ``rim_value`` holds its
    corners' ``x``, ``e1`` and ``e2`` (:func:`_outline_corners`). They must agree with the exact distance to
    the sheet at the leaf's centre and face centres within :data:`RIM_TOLERANCE` of its edge: where the
    reconstruction says the point lies over the sheet, its plane distance is the distance; elsewhere it is at
    most the distance (a lower bound, as a field must be).

    ``rim_code`` bit :data:`MIXED` is set where a closed part reaches the leaf (a corner's sample is the closed
    part's, or such a triangle lies within the leaf's diagonal of a corner): there the tracer keeps the plain
    term; elsewhere it draws the sheet itself, so the plain interpolant's own rendering of the sheet (a slab
    between lattice planes) does not widen the outline. Bit :data:`CONCAVE`: ``e = min(e1, e2)``.
    """
    from .sampling import rim_outline, rim_shell, trilinear_weights

    empty = np.zeros(0, np.int32), np.zeros((0, RIM_VALUES), np.float32), np.zeros(0, np.uint8)
    reach = rim_reach(field)
    if reach is None:
        return empty
    half = 0.5 * field.thickness
    span = adf.finest_cell * np.left_shift(np.int64(1), adf.max_level - adf.leaf_level.astype(np.int64))
    lo = adf.origin + adf.leaf_coord * span[:, None]
    band = half + RIM_BAND_CELLS * adf.finest_cell
    cand = np.flatnonzero(reach.near_boxes(lo, span.astype(np.float64), band + 1e-6 * adf.size))
    if not len(cand):
        return empty
    s = span[cand].astype(np.float64)
    centre = lo[cand] + 0.5 * s[:, None]
    _, edge, _ = reach.closest(centre)
    v = field._v
    tri = field._f[reach.triangle[edge]]
    a, b, c = v[tri[:, 0]], v[tri[:, 1]], v[tri[:, 2]]
    normal = np.cross(b - a, c - a)
    normal /= np.maximum(np.linalg.norm(normal, axis=1), 1e-300)[:, None]
    anchor = a + reach.center
    k = len(cand)
    corners = lo[cand][:, None, :] + lattice.CORNER_OFFSETS[None] * s[:, None, None]  # (k, 8, 3)
    x, e1, e2, concave = _outline_corners(reach, field, s, centre, corners, edge, normal, anchor, band)
    w = trilinear_weights(_CHECK_T)  # (7, 8)
    xs, es = x @ w.T, rim_outline(e1 @ w.T, e2 @ w.T, CONCAVE * concave[:, None])  # (k, 7)
    checks = (lo[cand][:, None, :] + _CHECK_T[None] * s[:, None, None]).reshape(-1, 3)
    exact = field.sheet_distance(checks).reshape(k, 7)
    tol = RIM_TOLERANCE * s[:, None]
    over = es <= 0
    good = (np.where(over, np.abs(np.abs(xs) - exact) <= tol, True) & (exact >= rim_shell(xs, es) - tol)).all(axis=1)
    # Only leaves the sheet's slab passes through (x is linear: its corners' range holds it): a leaf above or
    # below the sheet holds nothing of the drawn sheet, and its plain field is the distance (the band's tube around
    # the rim would otherwise hold about 2.5 times the leaves).
    slab = half + SLAB_CELLS * adf.finest_cell
    good &= (x.min(axis=1) <= slab) & (x.max(axis=1) >= -slab)
    keep = np.flatnonzero(good)
    values = np.concatenate([x, e1, e2], axis=1)[keep].astype(np.float32)
    # Mixed: a corner sampled from a closed part (its value below the sheet's shell there), or one within the
    # leaf's diagonal of a closed part's triangle.
    pts = corners[keep].reshape(-1, 3)
    shell_value = (field.sheet_distance(pts) - half).reshape(-1, 8)
    plain = adf.leaf_corner_values(cand[keep]).astype(np.float64)
    slack = 1e-6 * adf.size
    mixed = (plain < shell_value - slack).any(axis=1)
    mixed |= (reach.solid_distance(pts).reshape(-1, 8) <= np.sqrt(3.0) * s[keep, None] + half).any(axis=1)
    code = np.where(mixed, MIXED, 0).astype(np.uint8) | np.where(concave[keep], CONCAVE, 0).astype(np.uint8)
    return cand[keep].astype(np.int32), values, code
