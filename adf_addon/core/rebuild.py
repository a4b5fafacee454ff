"""Incremental rebuilds: an edited mesh's ADF from the previous one, re-sampling only what changed.

The result is the ADF :func:`.build.build` gives the edited mesh with the previous ADF's settings:
the same leaves, the same samples (each the float32 of the same float64 query). What makes that
possible is that the builder is top-down and local: a cell's subtree depends only on the field inside
the cell's box (its corners, test points and octant centres all lie there) and on the cell being
evaluated at all. So the rebuild runs the builder's own loop (``build(..., reuse=...)``), and at each
level hands it the cells whose box provably kept its field: those are not evaluated, and at the end
their subtrees are copied from the previous ADF (:class:`SubtreeReuse`).

When does a box keep its field? Let R be the triangles the edit removed and A those it added
(triangles compared by their vertex coordinates, :func:`mesh_diff`).

* **Distance.** With d_c the distance to the common triangles, |d_old| = min(d_c, d_R) and
  |d_new| = min(d_c, d_A); where dist(p, R ∪ A) > |d_new(p)| both equal d_c. For a box with centre c,
  half diagonal h and corner values v (new, exact): every p in it has |d_new(p)| ≤ max|v| + h and
  dist(p, R ∪ A) ≥ dist(c, R ∪ A) − h, so ``dist(c, R ∪ A) > max|v| + 2h`` keeps |d| in the whole box.
  (libigl computes a point's distance from its nearest triangle's vertices, so an unchanged nearest
  triangle gives the same float64.)
* **Sign** (``w > 1/2``, :mod:`.distance`). The winding number changes by Δw, the winding number of
  A minus R (R reversed). When the edit keeps the mesh's net boundary (moved vertices, a re-triangulated
  patch, an added or removed closed part), A − R is a closed chain: Δw is an integer, 0 outside its
  convex hull, so boxes outside the bounding ball (o, ρ) of R ∪ A keep their sign exactly. When it does
  not (a deleted face opens a hole), close the chain with a *cap*: the fan from o over its net boundary
  Γ. The closed chain's winding number is again 0 outside the ball, so there Δw is minus the cap's, and
  a triangle's solid angle is at most its area over its squared distance:
  ``|Δw(p)| ≤ A_cap / (4π (|p − o| − ρ)²)``. The old winding number needs the same care then, as it may
  sit near 1/2 anywhere: capping each connected hole rim of the old mesh the same way (fan from the
  rim's centre), w_old is an integer minus the caps' winding numbers, so it is within
  ``Σ A_c / (4π (|p − o_c| − ρ_c)²)`` of an integer outside every rim's ball. Where the two together stay
  below ``0.5 − 2 × allowance`` (libigl's reference error on each side), the reference sign cannot change.
  All of this is about the *exact* winding number, and it is the one that decides: the builder takes
  libigl's Barnes–Hut value only far from 1/2 and the exact one near it (:mod:`.distance`), so a sign
  depends on the triangles alone and an edit far away cannot flip it.

* **Sheets** (:mod:`.sheets`: the field is ``min(d, d_sheet − T/2)``). A triangle's class depends on
  the winding number at its two probes, so an unchanged triangle whose probes pass the sign test keeps
  its previous class (recorded in the previous ADF's ``info["sheets"]["face_list"]``) and only the
  others are probed again. The distance test reads ``|d| ≤ |f| + T/2`` (a sheet triangle is a triangle),
  and a box must also be farther than ``max|v| + 2h + T/2`` from the sheet triangles that are in one
  classification and not the other: then the common sheets' shell is unchanged and the others' lies
  above the field there. The side masks of the sheet leaves are recomputed on the merged ADF.

* **A new level ceiling** (:mod:`.ceiling`: Build ADFs for View after the camera moved). A cell's
  verdict also depends on the ceiling over its box, so a subtree is reused only where the old and new
  ceilings agree on every grid cell the box overlaps; elsewhere the cells are evaluated again, and with
  the mesh unchanged every previous sample is known (none is queried twice): only the new, finer cells'
  points are. :func:`refine` is that rebuild with the mesh kept.

Where the previous ADF cannot be reused the rebuild is a full build and says why
(``info["rebuild"]["reason"]``): the edit moved the mesh's bounding box (the cubic domain is the
mesh's, so every sample would move), the previous ADF is crack-free (its samples are constrained, not
the field's), it was stopped by its memory budget, it was not built from the mesh given as previous,
or a new ceiling is deeper than its lattice.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from . import lattice
from .adf import ADF
from .build import ProgressFn, build, cubic_domain
from .ceiling import LevelCeiling
from .distance import SignedDistance
from .errors import ParameterError
from .mesh import Mesh
from .params import BYTES_PER_CACHED_SAMPLE, BYTES_PER_CELL, BYTES_PER_FACE, BuildParams
from .sheets import SheetField, Sheets, detect, probe_offset, resolve_thickness
from .tolerance import tol
from .winding_bound import Rims, WindingBound, fan_areas

#: Slack (domain units) on the geometric tests, far above float64 rounding of the distances compared.
_EPS_RELATIVE = 1e-9
#: The sign test's bar: w stays this far from 1/2 on both sides of the edit (two reference allowances).
_SIGN_BAR = 0.5 - 2.0 * tol.winding_error_allowance


@dataclass(frozen=True)
class MeshDiff:
    """The triangles an edit removed and added, and the winding-number change they can cause.

    Attributes:
        removed: (r, 3, 3) float64 triangles of the old mesh not in the new one.
        added: (a, 3, 3) float64 triangles of the new mesh not in the old one.
        centre: (3,) float64 and ``radius``: a ball holding every changed triangle.
        chain_boundary: weighted length LΓ of the net boundary of A − R (0: the edit keeps the mesh's
            boundary, so the winding number changes only inside the ball).
        cap_area: the area of the fan from ``centre`` over that boundary (the cap closing A − R).
    """

    removed: np.ndarray
    added: np.ndarray
    centre: np.ndarray
    radius: float
    chain_boundary: float
    cap_area: float = 0.0

    @property
    def changed(self) -> int:
        return len(self.removed) + len(self.added)


def _triangle_bits(mesh: Mesh) -> np.ndarray:
    """(F, 9) uint64: each triangle's 9 float64 coordinates in its vertex order, as bits."""
    return np.ascontiguousarray(mesh.vertices[mesh.faces].reshape(len(mesh.faces), 9)).view(np.uint64)


def _row_hash(bits: np.ndarray) -> np.ndarray:
    """(F,) uint64 mixing hash of (F, 9) uint64 rows (collisions are checked by the caller)."""
    h = np.full(len(bits), 0xCBF29CE484222325, dtype=np.uint64)
    with np.errstate(over="ignore"):
        for k in range(bits.shape[1]):
            h ^= bits[:, k]
            h *= np.uint64(0x100000001B3)
            h ^= h >> np.uint64(29)
    return h


def match_faces(old: Mesh, new: Mesh) -> np.ndarray:
    """(F_new,) int64: the index of the old triangle with the same coordinates in the same vertex order, or -1.

    A rotated vertex order counts as a change (libigl's distance is computed from that order); vertex
    renumbering alone changes nothing.
    """
    old_bits, new_bits = _triangle_bits(old), _triangle_bits(new)
    old_hash, new_hash = _row_hash(old_bits), _row_hash(new_bits)
    order = np.argsort(old_hash, kind="stable")
    pos = np.minimum(np.searchsorted(old_hash[order], new_hash), len(order) - 1) if len(order) else None
    if pos is None:
        return np.full(len(new_bits), -1, dtype=np.int64)
    candidate = order[pos]
    same = (old_hash[candidate] == new_hash) & np.all(old_bits[candidate] == new_bits, axis=1)
    return np.where(same, candidate, -1).astype(np.int64)


def mesh_diff(old: Mesh, new: Mesh, match: np.ndarray | None = None) -> MeshDiff:
    """The triangles of ``old`` missing from ``new`` and those of ``new`` missing from ``old``
    (``match``: :func:`match_faces` of the two, if already known)."""
    match = match_faces(old, new) if match is None else match
    kept = np.zeros(len(old.faces), dtype=bool)
    kept[match[match >= 0]] = True
    removed = old.vertices[old.faces[~kept]]
    added = new.vertices[new.faces[match < 0]]
    tris = np.concatenate([removed, added]).reshape(-1, 3)
    if not len(tris):
        return MeshDiff(removed, added, np.zeros(3), 0.0, 0.0)
    lo, hi = tris.min(axis=0), tris.max(axis=0)
    centre = (lo + hi) / 2.0
    radius = float(np.sqrt(((tris - centre) ** 2).sum(axis=1).max()))
    # A − R as one soup, R reversed: its net boundary (welded by position) is what Δw depends on.
    soup = np.concatenate([added, removed[:, ::-1]]).reshape(-1, 3) - centre
    bound = WindingBound(soup, np.arange(len(soup), dtype=np.int64).reshape(-1, 3))
    cap = float((bound.weights * fan_areas(np.zeros(3), soup[bound.edges[:, 0]], soup[bound.edges[:, 1]])).sum())
    return MeshDiff(removed, added, centre, radius, bound.length, cap)


def _reduced(margins: np.ndarray, change: np.ndarray) -> np.ndarray:
    """float32 sign margins (negative inside) lowered by a bound of the winding number's change (0: none left)."""
    left = np.maximum(np.abs(margins.astype(np.float64)) - change, 0.0)
    out = (np.sign(margins) * left).astype(np.float32)
    out[np.abs(out.astype(np.float64)) > left] = 0.0  # float32 rounding must not raise a margin
    return out


class _TriangleDistance:
    """Exact distance from points to a small triangle soup ((k, 3, 3) float64), in a frame centred at ``centre``."""

    def __init__(self, triangles: np.ndarray, centre: np.ndarray):
        from .libigl import igl_module

        self.count = len(triangles)
        self._centre = centre
        if self.count:
            self._v = np.ascontiguousarray(triangles.reshape(-1, 3) - centre)
            self._f = np.arange(len(self._v), dtype=np.int64).reshape(-1, 3)
            self._tree = igl_module().AABB()
            self._tree.init(self._v, self._f)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """(m,) float64 distance of (m, 3) points to the soup (inf when it is empty)."""
        if not self.count:
            return np.full(len(points), np.inf)
        d2, _, _ = self._tree.squared_distance(self._v, self._f, np.ascontiguousarray(points - self._centre))
        return np.sqrt(d2)


class SubtreeReuse:
    """The builder's hook (``build(..., reuse=...)``): which cells keep the previous ADF's subtree.

    Args:
        previous: the previous ADF (same domain, settings and kind as the build).
        diff: :func:`mesh_diff` of the previous mesh and the new one.
        old_rims: the previous mesh's :class:`.winding_bound.Rims` (read only when the edit opens or closes
            the boundary; None otherwise).
    """

    def __init__(self, previous: ADF, diff: MeshDiff, old_rims: Rims | None, ceiling: LevelCeiling | None = None):
        self.previous = previous
        # Only where the old and the new level ceilings agree can a subtree be the previous one: the grid of
        # their differences, computed once (None: the same ceiling everywhere).
        old = previous.ceiling or LevelCeiling.uniform(previous.max_level)
        new = ceiling or old
        self._ceiling_change = None if new == old else new.changes_from(old)
        self.diff = diff
        self.old_rims = old_rims
        self._starts = previous.leaf_start
        self._eps = _EPS_RELATIVE * previous.size
        self._changed = _TriangleDistance(np.concatenate([diff.removed, diff.added]), diff.centre)
        self._sheets = None  # set by :meth:`set_sheets`
        self._half_shell = 0.0
        self.known_points = 0
        #: Previous leaf index ranges [i, j) of the subtrees reused so far.
        self._ranges: list[np.ndarray] = []
        self.reused_cells = 0
        self.tested_cells = 0
        self.seconds = 0.0

    def take(self, level, coords, morton, corner_values, evaluate, crossing, parent_same) -> np.ndarray:
        """(n,) bool: cells of ``level`` (``coords`` (n, 3), ``morton`` (n,), ``corner_values`` (n, 8) float64)
        whose subtree is the previous ADF's.

        Only cells the build evaluates (``evaluate`` (n,) bool) qualify, and of those the ones the previous
        build evaluated too: the cells it split, and its leaves of this level that are ``crossing`` (n,)
        bool, of a global ADF (every kind evaluates those), or whose parent's estimate is the previous
        one (``parent_same`` (n,) bool, :meth:`same_values`: a surface ADF evaluates a non-crossing cell
        by its parent's estimate). With the same field in the box the verdict and every descendant's are
        then the same.
        """
        t0 = time.perf_counter()
        prev = self.previous
        L = prev.max_level
        shift = 3 * (L - level)
        lo = np.searchsorted(self._starts, morton << shift)
        hi = np.searchsorted(self._starts, (morton + 1) << shift)
        split = hi - lo >= 2  # a split cell has at least 8 leaves below
        leaf_here = (hi - lo == 1) & (prev.leaf_level[np.minimum(lo, prev.leaf_count - 1)] == level)
        if prev.kind != "global":
            leaf_here &= crossing | parent_same
        candidate = np.flatnonzero(evaluate & (split | leaf_here))
        if self._ceiling_change is not None and len(candidate):
            candidate = candidate[self._ceiling_change.at(level, coords[candidate]) == 0]
        keep = np.zeros(len(coords), dtype=bool)
        self.tested_cells += len(candidate)
        if len(candidate):
            cell = self.previous.size / (1 << level)
            half_diag = np.sqrt(3.0) / 2.0 * cell
            centre = self.previous.origin + (coords[candidate] + 0.5) * cell
            same = self._same_field(centre, half_diag, np.abs(corner_values[candidate]).max(axis=1))
            keep[candidate[same]] = True
            self._ranges.append(np.stack([lo[keep], hi[keep]], axis=1))
            self.reused_cells += int(np.count_nonzero(same))
        self.seconds += time.perf_counter() - t0
        return keep

    def set_sheets(self, triangles: np.ndarray, half_shell: float) -> None:
        """The sheet triangles (k, 3, 3) in one classification and not the other, and the shell's half thickness T/2.

        Boxes farther from them than ``|f| + T/2`` reach keep the shell's part of the field: the
        common sheet triangles' distance is unchanged, and the others' is above the field there.
        """
        self._sheets = _TriangleDistance(triangles, self.diff.centre)
        self._half_shell = float(half_shell)

    def _same_field(self, centre: np.ndarray, half_diag: float, corner_abs_max: np.ndarray) -> np.ndarray:
        """(m,) bool: do boxes (centres (m, 3), half diagonal, largest |corner|) keep their field (module docstring)?"""
        diff = self.diff
        keep = np.ones(len(centre), dtype=bool)
        # |d| <= |f| + T/2 for the sampled field f = min(d, d_sheet - T/2): a sheet triangle is a triangle.
        reach = corner_abs_max + 2.0 * half_diag + self._half_shell + self._eps
        if self._sheets is not None and self._sheets.count:
            keep &= self._sheets.distance(centre) > reach
        if not self._changed.count:
            return keep
        ball = np.linalg.norm(centre - diff.centre, axis=1) - diff.radius  # a lower bound of dist(c, R ∪ A)
        near = np.flatnonzero(ball <= reach)  # only these need the exact distance
        keep[near] &= self._changed.distance(centre[near]) > reach[near]
        # Outside the changed triangles' ball (the box's nearest point at least this far from its centre).
        gap = ball - half_diag - self._eps
        keep &= gap > 0.0
        if diff.chain_boundary > 0.0:
            # An open chain: |Δw| by its cap, and how far the old w may be from an integer by the old caps.
            out = np.flatnonzero(keep)
            change = diff.cap_area / (4.0 * np.pi * gap[out] ** 2)
            if self.old_rims.count:
                change = change + self.old_rims.integer_distance_bound(centre[out], half_diag, self._eps)
            keep[out] = change < _SIGN_BAR
        return keep

    def _chain_change(self, points: np.ndarray) -> np.ndarray:
        """(m,) upper bound of |Δw| at points outside the changed triangles' ball (0 when the chain is closed)."""
        diff = self.diff
        if diff.chain_boundary == 0.0 or not self._changed.count:
            return np.zeros(len(points))
        gap = np.maximum(np.linalg.norm(points - diff.centre, axis=1) - diff.radius, 1e-300)
        return diff.cap_area / (4.0 * np.pi * gap**2)

    def same_values(self, level: int, coords: np.ndarray, values27: np.ndarray) -> np.ndarray:
        """(m,) bool: do evaluated cells (``coords`` (m, 3) of ``level``, float64 ``values27`` (m, 27) at their
        3x3x3 grid) hold the previous build's exact values at all 27 points, so their estimate is its?

        Only a cell the previous build split has all 27 as samples (its children's corners); it is
        compared value for value with the previous float64 samples.
        """
        exact = None if self.previous.source is None else self.previous.source.exact_samples
        if exact is None or not len(coords):
            return np.zeros(len(coords), dtype=bool)
        t0 = time.perf_counter()
        prev = self.previous
        half = 1 << (prev.max_level - level - 1)
        lat = coords[:, None, :] * (2 * half) + lattice.GRID27[None, :, :] * half  # (m, 27, 3)
        keys = lattice.sample_keys(lat.reshape(-1, 3), prev.max_level)
        pos = np.minimum(np.searchsorted(prev.sample_key, keys), prev.sample_count - 1)
        same = (prev.sample_key[pos] == keys) & (exact[pos] == values27.reshape(-1))
        self.seconds += time.perf_counter() - t0
        return same.reshape(-1, 27).all(axis=1)

    def known(self, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(found (Q,) bool, values (Q,) float64, margins (Q,) float32)`` at (Q, 3) finest-lattice points: the
        previous float64 sample and its sign margin (lowered by the winding number's change, for the
        neighbours' sign inheritance) where there is one and the point's own test (a box of size 0 with its
        previous value) shows the edit cannot have changed it; the builder queries the rest."""
        t0 = time.perf_counter()
        values = np.zeros(len(lat))
        margins = np.zeros(len(lat), dtype=np.float32)
        found = np.zeros(len(lat), dtype=bool)
        source = self.previous.source
        if source is not None and len(lat):
            prev = self.previous
            keys = lattice.sample_keys(lat, prev.max_level)
            pos = np.minimum(np.searchsorted(prev.sample_key, keys), prev.sample_count - 1)
            hit = np.flatnonzero(prev.sample_key[pos] == keys)
            old = source.exact_samples[pos[hit]]
            margin = source.margins[pos[hit]]
            points = prev.origin + lat[hit] * prev.finest_cell
            same = self._same_field(points, 0.0, np.abs(old))
            found[hit[same]] = True
            values[hit[same]] = old[same]
            margins[hit[same]] = _reduced(margin[same], self._chain_change(points[same]))
        self.known_points += int(np.count_nonzero(found))
        self.seconds += time.perf_counter() - t0
        return found, values, margins

    def merge(self, levels, coords, values, margins, starts):
        """The new leaves (``levels`` (n,), ``coords`` (n, 3), float64 corner ``values`` and float32 ``margins``
        (n, 8), finest Morton ``starts`` (n,)) joined with the reused subtrees' leaves, in Morton order.

        Returns ``(levels, coords, keys (S,), corner (N, 8) int32, values (S,), margins (S,) float32)`` as the
        builder's assembly does (float64 values and margins when the previous ADF keeps its source, else
        float32 values and no margins). A point named by both keeps the new value (the same point).
        """
        t0 = time.perf_counter()
        prev = self.previous
        L = prev.max_level
        ranges = np.concatenate(self._ranges) if self._ranges else np.zeros((0, 2), dtype=np.int64)
        lengths = ranges[:, 1] - ranges[:, 0]
        old = np.repeat(ranges[:, 0] - np.cumsum(lengths) + lengths, lengths) + np.arange(int(lengths.sum()))
        self.reused_leaves = len(old)
        used = np.zeros(prev.sample_count, dtype=bool)
        used[prev.leaf_corner[old].reshape(-1)] = True
        old_keys = prev.sample_key[used]
        new_keys, first, inverse = lattice.unique_keys(
            lattice.corner_keys(levels, coords, L).reshape(-1), lattice.key_bits(L), overwrite=True)
        keys = np.concatenate([old_keys, new_keys])  # both sorted and distinct: one sort, then drop repeats
        keys.sort(kind="stable")
        if len(keys) > 1:
            keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])]
        # float64 throughout when the previous samples are kept exact (the result then keeps its source).
        exact = None if prev.source is None else prev.source.exact_samples
        sample = np.empty(len(keys), dtype=np.float32 if exact is None else np.float64)
        to_new = np.full(prev.sample_count, -1, dtype=np.int64)
        to_new[used] = np.searchsorted(keys, old_keys)
        sample[to_new[used]] = (prev.sample_value if exact is None else exact)[used]
        at_new = np.searchsorted(keys, new_keys)
        sample[at_new] = values.reshape(-1)[first]
        margin = None
        if exact is not None:
            margin = np.empty(len(keys), dtype=np.float32)
            kept = np.flatnonzero(used)
            # A reused sample's margin, less the winding number's change there when the edit opened the boundary.
            change = np.zeros(len(kept))
            if self.diff.chain_boundary > 0.0:
                change = self._chain_change(prev.origin + prev.sample_lattice[kept] * prev.finest_cell)
            margin[to_new[kept]] = _reduced(prev.source.margins[kept], change)
            margin[at_new] = margins.reshape(-1)[first]
        corner = np.concatenate([at_new[inverse].reshape(-1, 8), to_new[prev.leaf_corner[old]]])
        all_levels = np.concatenate([levels, prev.leaf_level[old]])
        all_coords = np.concatenate([coords, prev.leaf_coord[old]])
        order = lattice.argsort_distinct(np.concatenate([starts, prev.leaf_start[old]]), 3 * L)
        self.seconds += time.perf_counter() - t0
        return all_levels[order], all_coords[order], keys, corner[order].astype(np.int32), sample, margin

    def summary(self) -> dict:
        """JSON-able facts of the reuse (``info["rebuild"]``), completed by :func:`rebuild`."""
        return {
            "incremental": True,
            "reason": None,
            "removed_faces": int(len(self.diff.removed)),
            "added_faces": int(len(self.diff.added)),
            "keeps_boundary": self.diff.chain_boundary == 0.0,
            "tested_subtrees": self.tested_cells,
            "reused_subtrees": self.reused_cells,
            "reused_leaves": int(getattr(self, "reused_leaves", 0)),
            "reused_points": self.known_points,
            "reuse_seconds": self.seconds,
        }


def _refusal(previous: ADF, previous_mesh: Mesh, mesh: Mesh, params: BuildParams) -> str | None:
    """Why ``previous`` cannot seed a rebuild of ``mesh`` (None: it can)."""
    info = previous.info or {}
    if params.target_error is not None:
        return "the previous ADF records a target error, not the settings planned from it"
    recorded = (info.get("mesh") or {}).get("hash")
    if recorded is not None and recorded != previous_mesh.content_hash:
        return "the previous ADF was not built from the previous mesh given"
    if info.get("budget_limited"):
        return "the previous ADF was stopped by its memory budget"
    if params.crack_free:
        return "crack-free ADFs store constrained samples, not the field's"
    origin, size = cubic_domain(mesh, params.padding)
    if size != previous.size or not np.array_equal(origin, previous.origin) or \
            not np.array_equal(mesh.bounds, previous_mesh.bounds):
        return "the edit moved the mesh's bounding box, so the domain and every sample move"
    if previous.max_level != params.level_ceiling or previous.kind != params.kind:
        return "the new level ceiling is deeper than the previous ADF's lattice"
    return None


def _previous_sheets(previous: ADF, previous_mesh: Mesh, offset: float) -> np.ndarray:
    """(F_old,) bool: the previous mesh's sheet triangles, from the ADF's record or probed again."""
    recorded = (previous.info or {}).get("sheets")
    faces = np.zeros(len(previous_mesh.faces), dtype=bool)
    if recorded is None or not recorded.get("faces"):
        return faces
    if "face_list" in recorded:
        faces[np.asarray(recorded["face_list"], dtype=np.int64)] = True
        return faces
    return detect(previous_mesh, SignedDistance(previous_mesh), offset).faces


def _classify_sheets(previous, previous_mesh, mesh, distance, match, reuse, params) -> None:
    """Seed the build's sheet classification of ``mesh`` (memoised on ``distance``) from the previous one.

    A triangle's class depends on w at its two probes: an unchanged triangle whose probes pass the sign
    test (a box of half diagonal ``offset`` around its centroid) keeps its previous class, the others are
    probed with the new oracle. Tells ``reuse`` the sheet triangles in one classification and not the other.
    """
    step = previous.finest_cell
    thickness = resolve_thickness(params.thickness, step)
    if thickness <= 0:
        return
    offset = probe_offset(thickness, step)
    old_faces = _previous_sheets(previous, previous_mesh, offset)
    v, f = mesh.vertices, mesh.faces
    faces = np.zeros(len(f), dtype=bool)
    faces[match >= 0] = old_faces[match[match >= 0]]
    centroid = v[f].mean(axis=1)
    again = (match < 0) | ~reuse._same_field(centroid, offset, np.zeros(len(f)))
    idx = np.flatnonzero(again)
    if len(idx):
        faces[idx] = detect(Mesh(v, f[idx]), distance, offset).faces
    sheets = Sheets(faces=faces, offset=float(offset))
    memo = distance.__dict__.setdefault("_sheet_fields", {})
    memo[(float(thickness), float(offset))] = (SheetField(distance, sheets, thickness) if sheets.count
                                               else distance, sheets)
    common = np.zeros(len(f), dtype=bool)
    common[match >= 0] = faces[match >= 0] & old_faces[match[match >= 0]]
    old_common = np.zeros(len(old_faces), dtype=bool)
    old_common[match[common]] = True
    changed = np.concatenate([previous_mesh.vertices[previous_mesh.faces[old_faces & ~old_common]],
                              v[f[faces & ~common]]])
    reuse.set_sheets(changed, 0.5 * thickness)


def rebuild(
    previous: ADF,
    mesh: Mesh,
    progress: ProgressFn | None = None,
    distance: SignedDistance | None = None,
    previous_mesh: Mesh | None = None,
    ceiling: LevelCeiling | None = None,
    error: float | None = None,
) -> ADF:
    """The ADF of the edited ``mesh`` with ``previous``'s settings, re-sampling only the cells the edit can reach.

    Args:
        previous: the ADF before the edit, built with ``keep_source`` (or a rebuild's result): its
            :class:`.source.BuildSource` holds the mesh it was built from and its float64 samples.
        mesh: the edited mesh.
        progress: as for :func:`.build.build` (may raise to cancel; nothing is changed then).
        distance: a prebuilt oracle for ``mesh``.
        previous_mesh: the mesh ``previous`` was built from, when it holds no source (its unchanged
            samples are then queried again: only its tree is reused).
        ceiling: a new level ceiling (:mod:`.ceiling`); default the previous ADF's (None there: its max
            level everywhere). Its deepest level becomes the max level.
        error: a new error threshold (default the previous one's): a different one makes it a full build.

    Returns:
        The new ADF, with its own source (so edits chain). ``info["rebuild"]`` says whether it was
        incremental (and if not, why), the triangles changed, the subtrees, leaves and samples reused,
        ``resampled_queries`` (the exact queries made) and ``seconds``.

    Raises:
        ParameterError: ``previous`` has no source and no ``previous_mesh`` is given.
    """
    if previous_mesh is None:
        if previous.source is None:
            raise ParameterError(
                "the previous ADF does not hold the mesh it was built from: build it with keep_source"
                " (the CLI's --keep-source) or pass previous_mesh")
        previous_mesh = previous.source.mesh
    params = BuildParams(**previous.params)
    ceiling = ceiling or previous.ceiling
    if ceiling is not None:
        params = replace(params, max_level=ceiling.max_level)
    t0 = time.perf_counter()
    reason = _refusal(previous, previous_mesh, mesh, params)
    if error is not None and float(error) != params.error:
        params = replace(params, error=float(error))
        reason = reason or "the error threshold changed, and with it every cell's verdict"
    reuse = None
    if reason is None:
        if distance is None:
            distance = SignedDistance(mesh)
        match = match_faces(previous_mesh, mesh)
        diff = mesh_diff(previous_mesh, mesh, match)
        # The old mesh's hole rims matter only when the edit opens or closes the boundary (module docstring).
        rims = WindingBound(previous_mesh.vertices, previous_mesh.faces).rims if diff.chain_boundary > 0.0 else None
        reuse = SubtreeReuse(previous, diff, rims, ceiling)
        _classify_sheets(previous, previous_mesh, mesh, distance, match, reuse, params)
        adf = build(mesh, params, progress=progress, distance=distance, reuse=reuse, ceiling=ceiling)
        # The budget: a full build would have checked it level by level; it cannot have stopped one
        # whose every cell (at most 8/7 of the leaves, each evaluated at most at 27 points) fits at once.
        cells = adf.leaf_count * 8 // 7 + 1
        worst = BYTES_PER_FACE * len(mesh.faces) + cells * (27 * BYTES_PER_CACHED_SAMPLE + 8 * BYTES_PER_CELL)
        if worst > params.max_memory_bytes:
            reason, reuse = "the memory budget could have stopped a full build", None
    if reuse is None:
        adf = build(mesh, params, progress=progress, distance=distance, keep_source=True, ceiling=ceiling)
        adf.info["rebuild"] = {"incremental": False, "reason": reason}
    else:
        adf.info["rebuild"] = reuse.summary()
        # Estimates of the reused cells are the previous build's: report the larger.
        adf.info["max_leaf_error_estimate"] = max(adf.info["max_leaf_error_estimate"],
                                                  (previous.info or {}).get("max_leaf_error_estimate", 0.0))
    adf.info["rebuild"]["resampled_queries"] = adf.info["exact_queries"]
    adf.info["rebuild"]["seconds"] = time.perf_counter() - t0
    return adf


def refine(previous: ADF, ceiling: LevelCeiling, progress: ProgressFn | None = None,
           distance: SignedDistance | None = None, error: float | None = None) -> ADF:
    """``previous``'s mesh under a new level ceiling (a new view): subtrees where the ceiling is unchanged are
    kept, the rest is evaluated again from the previous samples, and only new points are queried.

    Args:
        previous: an ADF holding its source (built with ``keep_source``, or a rebuild's result).
        ceiling: the new ceiling (its deepest level the max level).
        error: the new view's threshold, when it has one (a different one: a full build, with the reason).

    Raises:
        ParameterError: ``previous`` holds no source.
    """
    if previous.source is None:
        raise ParameterError("refining needs the mesh the ADF was built from: build it with keep_source")
    return rebuild(previous, previous.source.mesh, progress=progress, distance=distance, ceiling=ceiling,
                   error=error)
