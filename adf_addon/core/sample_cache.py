"""Exact signed distances on an ADF's finest lattice, each point evaluated once.

Neighbouring cells share corners and a cell's test points become its
children's corners, so the builder asks for many points more than once; the
cache keys them on the integer lattice (see :mod:`.lattice`) and sends only
new points to the distance oracle.

Sign inheritance: with each value the cache keeps the sample's certified sign
*margin* (float32, a lower bound of |w - 1/2|, see
:meth:`.distance.SignedDistance.signed_and_margin`). When the builder names
the known samples ``near`` each requested point (a cell's corners for its test
points), a new point p inherits the sign of a neighbour q with
``|p - q| < |d(q)|`` if q's margin exceeds the bound on w's change over that
distance (:meth:`.winding_bound.WindingBound.change_bound`) by more than
``tol.winding_error_allowance``: then the winding number at p, exact or at
libigl's reference accuracy, is on q's side of 1/2, and only |d| is queried.
"""

from __future__ import annotations

import time

import numpy as np

from . import lattice
from .distance import SignedDistance
from .tolerance import tol


class SampleCache:
    """Sorted ``keys`` (K,) int64 with their signed distances ``values`` (K,) float64
    and sign margins ``margins`` (K,) float32 (negative inside)."""

    def __init__(self, distance: SignedDistance, origin: np.ndarray, step: float, max_level: int):
        self.distance = distance
        self.origin = origin
        self.step = step
        self.max_level = max_level
        self.keys = np.empty(0, dtype=np.int64)
        self.values = np.empty(0, dtype=np.float64)
        self.margins = np.empty(0, dtype=np.float32)
        #: Seconds spent in the distance oracle.
        self.seconds = 0.0
        #: Seconds spent deciding which new points inherit a sign.
        self.inherit_seconds = 0.0
        #: New points whose sign was inherited (no winding number computed).
        self.inherited = 0

    def __len__(self) -> int:
        return len(self.keys)

    def get(self, lattice_points: np.ndarray, progress=None, near: np.ndarray | None = None) -> np.ndarray:
        """Signed distances (float64) at integer ``lattice_points`` (..., 3); same leading shape.

        ``near``: optional (M, C, 3) lattice points already in the cache, C
        neighbours for each of M congruent groups of requested points
        (``lattice_points`` then has shape (M, K, 3), every group placed the
        same way relative to its neighbours — e.g. the (M, 19, 3) test points
        of M cells of one level with their (M, 8, 3) corners); new points may
        inherit a neighbour's sign.
        """
        shape = lattice_points.shape[:-1]
        flat = lattice_points.reshape(-1, 3)
        keys = lattice.sample_keys(flat, self.max_level)
        pos = np.searchsorted(self.keys, keys)
        known = pos < len(self.keys)
        known[known] = self.keys[pos[known]] == keys[known]
        if known.all():
            return self.values[pos].reshape(shape)
        out = np.empty(len(keys))
        out[known] = self.values[pos[known]]
        requests = np.flatnonzero(~known)
        missing, first, inverse = np.unique(keys[requests], return_index=True, return_inverse=True)
        request = requests[first]  # one request naming each new point
        lat = flat[request]
        inherited = None
        if near is not None and self.distance.sign_inheritance:
            t0 = time.perf_counter()
            inherited = self._certificates(lattice_points, near, request)
            self.inherited += int(np.count_nonzero(inherited))
            self.inherit_seconds += time.perf_counter() - t0
        # Morton order keeps consecutive queries close in space: libigl's tree
        # traversals then share cache lines (about 10% faster than key order).
        order = np.argsort(lattice.morton_encode(lat), kind="stable")
        t0 = time.perf_counter()
        values, margins = self.distance.signed_and_margin(
            self.origin + lat[order] * self.step,
            inherited=None if inherited is None else inherited[order],
            progress=progress,
        )
        self.seconds += time.perf_counter() - t0
        new_values = np.empty(len(missing))
        new_margins = np.empty(len(missing), dtype=np.float32)
        new_values[order], new_margins[order] = values, margins
        out[requests] = new_values[inverse.ravel()]
        # Both key lists are sorted: inserting is a linear merge.
        at = np.searchsorted(self.keys, missing)
        self.keys = np.insert(self.keys, at, missing)
        self.values = np.insert(self.values, at, new_values)
        self.margins = np.insert(self.margins, at, new_margins)
        return out.reshape(shape)

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Values of keys known to be cached."""
        return self.values[np.searchsorted(self.keys, keys)]

    def _certificates(self, points: np.ndarray, near: np.ndarray, request: np.ndarray) -> np.ndarray:
        """(N,) float64 margins that requested points inherit from their cached neighbours; 0: none.

        ``points`` (M, K, 3) and ``near`` (M, C, 3) as for :meth:`get`;
        ``request`` (N,) flat indices into ``points`` of the new points. A new
        point inherits from the first of its (up to 4) nearest neighbours q
        whose margin, less the bound on w's change over |p - q|, still exceeds
        ``tol.winding_error_allowance``; its margin is that remainder. The
        bound uses a lower bound of q's distance to the mesh's net boundary
        (far from the holes it is large): the distance from the centre of the
        group's neighbours less their spread. The groups are congruent, so
        |p - q| takes a few values, the same in every group.
        """
        bound = self.distance.winding_bound
        m, k, c = points.shape[0], points.shape[1], near.shape[1]
        offsets = points[0][:, None, :] - near[0][None, :, :]  # (K, C, 3) lattice units
        if not np.array_equal(points[-1][:, None, :] - near[-1][None, :, :], offsets):
            raise ValueError("sample cache: the groups of requested points are not congruent to their neighbours")
        r2 = (offsets**2).sum(axis=-1)  # (K, C)
        # The ball's bound grows fast with |p - q|: the nearest neighbours are the ones that certify.
        nearest = np.argsort(r2, axis=1, kind="stable")[:, : min(4, c)]  # (K, C')
        distinct, which = np.unique(np.take_along_axis(r2, nearest, axis=1), return_inverse=True)
        which = which.reshape(nearest.shape)
        r = np.sqrt(distinct.astype(np.float64)) * self.step  # (n_r,)
        near_keys = lattice.sample_keys(near, self.max_level).reshape(-1)  # (M*C,)
        pos = np.minimum(np.searchsorted(self.keys, near_keys), len(self.keys) - 1)
        if not np.array_equal(self.keys[pos], near_keys):
            raise ValueError("sample cache: the neighbours named in near must already be cached")
        radius = np.abs(self.values[pos])
        margin = self.margins[pos].astype(np.float64)
        # What a neighbour may hand on: its margin less the allowance for the
        # reference's own error at p (which must be on the same side of 1/2).
        strength = np.abs(margin) - tol.winding_error_allowance
        boundary = None
        if bound.length > 0.0:
            # dist(q, ∂S) ≥ dist(centre, ∂S) - |q - centre| with the centre of a
            # group's neighbours: one small-tree query per group, not per neighbour.
            useful = ((strength > 0.0) & (radius > r[0])).reshape(m, c).any(axis=1)
            middle = near[0].mean(axis=0)  # congruent groups: one offset from the first neighbour
            centre = near[:, 0] + (middle - near[0, 0])  # (M, 3) lattice units
            spread = float(np.sqrt(((near[0] - middle) ** 2).sum(axis=-1).max())) * self.step
            dist = np.zeros(m)
            groups = np.flatnonzero(useful)
            dist[groups] = bound.boundary_distance(self.distance._local(self.origin + centre[groups] * self.step))
            boundary = np.repeat(dist - spread, c)
        reach = bound.certified_radius(radius, strength, boundary)  # (M*C,)
        # Try each point's nearest neighbours in turn; most are settled by the first.
        cell, j = np.divmod(request, k)
        base = cell * c
        r_of = r[which]  # (K, C') |p - q| of each point's candidate neighbours
        inherited = np.zeros(len(request))
        todo = np.arange(len(request))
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
