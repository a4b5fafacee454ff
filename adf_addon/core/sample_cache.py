"""Exact signed distances at a level's test points, each distinct lattice point queried once.

The builder asks for two kinds of points: the root's 8 corners, then, level
by level, the 19 test points (centre, face centres, edge midpoints) of the
cells it evaluates. A level-l test point has a coordinate that is an odd
multiple of half a level-l cell, while every earlier sample (corners and test
points of coarser cells) lies on the level-l lattice, so **no test point was
ever queried before**: the only repeats are within one level, where two
evaluated neighbours share a face centre and up to four an edge midpoint.
Those are removed by one sort of packed (key, slot) words
(:func:`.lattice.unique_keys`), and the values of known points (a cell's
corners) travel with the cells in the builder, so nothing is stored or looked
up here — earlier versions kept every sample in a sorted key array, searched
it for each request and inserted into it per level (issue 12: about 1.3 s of
CPU in a level-8 bunny build, cProfile).

Sign inheritance: with each value the builder keeps the sample's certified
sign *margin* (float32, a lower bound of |w - 1/2|, see
:meth:`.distance.SignedDistance.signed_and_margin`). A new test point p
inherits the sign of a corner q of its cell with ``|p - q| < |d(q)|`` if q's
margin exceeds the bound on w's change over that distance
(:meth:`.winding_bound.WindingBound.change_bound`) by more than
``tol.winding_error_allowance``: then the winding number at p, exact or at
libigl's reference accuracy, is on q's side of 1/2, and only |d| is queried.
A point shared by several cells is decided by the first of them in the
level's (Morton) order.
"""

from __future__ import annotations

import time

import numpy as np

from . import lattice
from .distance import SignedDistance
from .sampling import trilinear_weights
from .tolerance import tol

GRID27 = lattice.GRID27
_IS_CORNER = np.all(GRID27 != 1, axis=1)
#: Indices into the 27 grid of the 8 corners (in corner order) and of the 19 test points.
CORNER27 = np.array([int(np.flatnonzero(np.all(GRID27 == 2 * off, axis=1))[0]) for off in lattice.CORNER_OFFSETS])
TEST27 = np.flatnonzero(~_IS_CORNER)
#: (19, 3) test points and (8, 3) corners of a cell in half-cell units.
TEST_HALF = GRID27[TEST27]
CORNER_HALF = GRID27[CORNER27]
#: (8, 3) a cell's octant centres (its children's centres, child order) in quarter-cell units, and
#: (8, 8) the corners' trilinear weights there.
OCTANT_QUARTER = 2 * lattice.CORNER_OFFSETS + 1
OCTANT_WEIGHTS = trilinear_weights(OCTANT_QUARTER / 4.0)


class SampleCache:
    """Queries the distance oracle for a build's new samples and counts them.

    Args:
        distance: the field's oracle (a :class:`.distance.SignedDistance` or a sheet field).
        origin: (3,) float64 lattice origin; ``step`` the finest cell; ``max_level`` L.
    """

    def __init__(self, distance: SignedDistance, origin: np.ndarray, step: float, max_level: int, known=None):
        self.distance = distance
        #: ``known(lattice (Q, 3)) -> (found (Q,) bool, values (Q,) float64, margins (Q,) float32)``: test
        #: points whose exact value is already known (an incremental rebuild's unchanged samples,
        #: :mod:`.rebuild`, which counts them); not queried.
        self.known = known
        self.origin = origin
        self.step = step
        self.max_level = max_level
        #: Distinct lattice points queried so far (each exactly once).
        self.queried = 0
        #: Seconds spent in the distance oracle.
        self.seconds = 0.0
        #: Seconds spent deciding which new points inherit a sign.
        self.inherit_seconds = 0.0
        #: New points whose sign was inherited (no winding number computed).
        self.inherited = 0

    def __len__(self) -> int:
        return self.queried

    def corners(self, lattice_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(values (N, 8) float64, margins (N, 8) float32)`` at the distinct (N, 8, 3) lattice corners of N cells.

        Only for corners never queried before that are all distinct (the root cell's).
        """
        flat = lattice_points.reshape(-1, 3)
        values, margins = self._query(flat, None, None)
        return values.reshape(lattice_points.shape[:-1]), margins.reshape(lattice_points.shape[:-1])

    def test_points(
        self,
        level: int,
        coords: np.ndarray,
        corner_values: np.ndarray,
        corner_margins: np.ndarray,
        progress=None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Values and margins at the 19 test points of M evaluated cells of one level.

        Args:
            level: the cells' level (< L).
            coords: (M, 3) int64 cell coordinates at that level, distinct.
            corner_values: (M, 8) float64 signed distances at their corners (corner order).
            corner_margins: (M, 8) float32 certified sign margins there (0: none).
            progress: ``progress(done, total)`` over this level's queries.

        Returns:
            ``(values (M, 19) float64, margins (M, 19) float32)`` in test-point
            order (``TEST27``); a point shared by several cells has one value.
        """
        m = len(coords)
        span = 1 << (self.max_level - level)
        half = span // 2
        # Keys on the level-(l+1) lattice, in half cells: a cell's key plus one constant per test point.
        base = lattice.sample_keys(coords * 2, level + 1)  # (M,)
        keys = base[:, None] + lattice.sample_keys(TEST_HALF, level + 1)[None, :]  # (M, 19)
        _, request, inverse = lattice.unique_keys(keys.reshape(-1), lattice.key_bits(level + 1), overwrite=True)
        # Number the new points in the order of the cells naming them first (cells are Morton-ordered)
        # and query them in that order: consecutive queries stay close in space, so libigl's traversals
        # share cache lines (as fast as sorting the points themselves by Morton code, measured; about 12%
        # faster than key order), and the slots read the results back nearly in sequence.
        order = lattice.argsort_distinct(request, max(1, (19 * m - 1).bit_length()))
        rank = np.empty(len(request), dtype=inverse.dtype)
        rank[order] = np.arange(len(request), dtype=inverse.dtype)
        slot = rank[inverse]  # (M*19,) each slot's new point, in query order
        cell, j = np.divmod(request[order], 19)
        lat = coords[cell] * span + TEST_HALF[j] * half  # (Q, 3) lattice points of the distinct new points
        inherited = None
        if self.distance.sign_inheritance:
            t0 = time.perf_counter()
            inherited = self._certificates(coords, span, corner_values, corner_margins, cell, j, TEST_HALF * half)
            self.inherited += int(np.count_nonzero(inherited))
            self.inherit_seconds += time.perf_counter() - t0
        if self.known is None:
            values, margins = self._query(lat, inherited, progress, in_order=True)
        else:
            # A known value comes with its sign certificate (still valid for the new mesh, or lowered).
            found, values, margins = self.known(lat)
            ask = np.flatnonzero(~found)
            values[ask], margins[ask] = self._query(
                lat[ask], None if inherited is None else inherited[ask], progress, in_order=True)
        return values[slot].reshape(m, 19), margins[slot].reshape(m, 19)

    def octant_errors(self, level: int, coords: np.ndarray, corner_values: np.ndarray,
                      corner_margins: np.ndarray) -> np.ndarray:
        """(M,) float64: the largest |exact - trilinear| of M cells of one level at their 8 octant centres.

        The octant centres (the children's centres, a quarter cell in from each corner) lie off the
        level's half-cell lattice, between its test points: exact values there, each cell's own (no
        deduplication: neighbours share none), counted as queries; their signs are inherited from the
        corners as the test points' are; ``corner_values @ OCTANT_WEIGHTS.T`` is the cell's
        reconstruction there.
        """
        m = len(coords)
        span = 1 << (self.max_level - level)
        points = OCTANT_QUARTER * (span / 4.0)  # (8, 3) finest-cell units from corner 0
        lat = coords[:, None, :] * span + points[None, :, :]  # (M, 8, 3)
        inherited = None
        if self.distance.sign_inheritance:
            t0 = time.perf_counter()
            cell, j = np.repeat(np.arange(m), 8), np.tile(np.arange(8), m)
            inherited = self._certificates(coords, span, corner_values, corner_margins, cell, j, points)
            self.inherited += int(np.count_nonzero(inherited))
            self.inherit_seconds += time.perf_counter() - t0
        t0 = time.perf_counter()
        values, _ = self.distance.signed_and_margin(self.origin + lat.reshape(-1, 3) * self.step, inherited=inherited)
        self.seconds += time.perf_counter() - t0
        self.queried += len(values)
        return np.abs(values.reshape(-1, 8) - corner_values @ OCTANT_WEIGHTS.T).max(axis=1)

    def _query(
        self, lat: np.ndarray, inherited: np.ndarray | None, progress, in_order: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(values (Q,) float64, margins (Q,) float32)`` of (Q, 3) distinct new lattice points, in their order.

        They are queried in Morton order (close in space, see :meth:`test_points`) unless ``in_order``
        says their own order is already local.
        """
        order = None
        if not in_order:
            order = lattice.argsort_distinct(lattice.morton_encode(lat), 3 * (self.max_level + 1))
        t0 = time.perf_counter()
        values, margins = self.distance.signed_and_margin(
            self.origin + (lat if order is None else lat[order]) * self.step,
            inherited=inherited if inherited is None or order is None else inherited[order],
            progress=progress,
        )
        self.seconds += time.perf_counter() - t0
        self.queried += len(lat)
        if order is None:
            return values, margins
        out_values = np.empty(len(lat))
        out_margins = np.empty(len(lat), dtype=np.float32)
        out_values[order], out_margins[order] = values, margins
        return out_values, out_margins

    def _certificates(
        self,
        coords: np.ndarray,
        span: int,
        corner_values: np.ndarray,
        corner_margins: np.ndarray,
        cell: np.ndarray,
        j: np.ndarray,
        points: np.ndarray,
    ) -> np.ndarray:
        """(Q,) float64 margins that new points inherit from their cell's corners; 0: none.

        ``cell`` (Q,) and ``j`` (Q,): the cell (row of ``coords``) and point
        (row of ``points`` (P, 3), finest-cell units from the cell's corner 0:
        the 19 test points, or the 8 octant centres) naming each new point. A new point inherits from the
        first of its (up to 4) nearest corners q whose margin, less the bound
        on w's change over |p - q|, still exceeds
        ``tol.winding_error_allowance``; its margin is that remainder. The
        bound uses a lower bound of q's distance to the mesh's net boundary
        (far from the holes it is large): the distance from the cell's centre
        less its half diagonal. The cells are congruent, so |p - q| takes a
        few values, the same in every cell.
        """
        bound = self.distance.winding_bound
        half = span // 2
        m, c = len(coords), 8
        offsets = points[:, None, :] - CORNER_HALF[None, :, :] * half  # (P, 8, 3) finest-cell units
        r2 = (offsets**2).sum(axis=-1)  # (P, 8)
        # The ball's bound grows fast with |p - q|: the nearest corners are the ones that certify.
        nearest = np.argsort(r2, axis=1, kind="stable")[:, :4]  # (P, 4)
        distinct, which = np.unique(np.take_along_axis(r2, nearest, axis=1), return_inverse=True)
        which = which.reshape(nearest.shape)
        r = np.sqrt(distinct.astype(np.float64)) * self.step  # (n_r,)
        radius = np.abs(corner_values).reshape(-1)  # (M*8,)
        margin = corner_margins.reshape(-1).astype(np.float64)
        # What a corner may hand on: its margin less the allowance for the
        # reference's own error at p (which must be on the same side of 1/2).
        strength = np.abs(margin) - tol.winding_error_allowance
        boundary = None
        if bound.length > 0.0:
            # dist(q, ∂S) ≥ dist(centre, ∂S) - |q - centre| with the cell's centre:
            # one small-tree query per cell, not per corner.
            useful = ((strength > 0.0) & (radius > r[0])).reshape(m, c).any(axis=1)
            corner0 = CORNER_HALF * half  # (8, 3) one cell's corners, lattice units from its corner 0
            middle = corner0.mean(axis=0)
            spread = float(np.sqrt(((corner0 - middle) ** 2).sum(axis=-1).max())) * self.step
            dist = np.zeros(m)
            groups = np.flatnonzero(useful)
            centre = coords[groups] * span + middle  # (G, 3) lattice units
            dist[groups] = bound.boundary_distance(self.distance._local(self.origin + centre * self.step))
            boundary = np.repeat(dist - spread, c)
        reach = bound.certified_radius(radius, strength, boundary)  # (M*8,)
        # Try each point's nearest corners in turn; most are settled by the first.
        base = cell * c
        r_of = r[which]  # (P, 4) |p - q| of each point's candidate corners
        inherited = np.zeros(len(cell))
        todo = np.arange(len(cell))
        for s in range(nearest.shape[1]):
            if not len(todo):
                break
            jt = j[todo]
            q = base[todo] + nearest[jt, s]
            rq = r_of[jt, s]
            hit = np.flatnonzero(reach[q] > rq)
            q, rq = q[hit], rq[hit]
            left = np.abs(margin[q]) - bound.change_bound(radius[q], rq, None if boundary is None else boundary[q])
            # The closed-form reach may round past the bound: check the remainder itself.
            good = left > tol.winding_error_allowance
            inherited[todo[hit[good]]] = np.sign(margin[q[good]]) * left[good]
            settled = np.zeros(len(todo), dtype=bool)
            settled[hit[good]] = True
            todo = todo[~settled]
        return inherited
