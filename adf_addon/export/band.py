"""The ADF's values on its finest lattice, in a narrow band around a level — pure numpy.

An ADF of depth L is a function on the cube; its finest lattice
``{0 .. 2^L}^3`` is exactly a voxel grid of voxel size = the finest cell. This
module evaluates the field at the lattice points whose value lies within
``half_width`` voxels of ``iso``, without ever touching the rest of the
cube:

1. candidate leaves: the trilinear interpolant of a leaf stays within its
   corners' [min, max], so a leaf whose corner interval misses
   ``[iso - w, iso + w]`` holds no band point and is skipped;
2. each candidate leaf of span ``s`` finest cells owns the ``s^3`` lattice
   points of its half-open box ``[c s, (c+1) s)^3`` — the half-open boxes of
   all leaves tile the lattice, so every point is evaluated once; a leaf whose
   corners straddle ``iso`` gives its closed box (the points near ``iso`` and
   both ends of every box edge the level crosses; duplicates keep the owner's
   value);
3. values: the leaf's trilinear interpolant, one (8, s^3) weight matrix per
   level; points that are stored samples take the stored value itself (at a
   T-junction the coarse leaf's interpolant and the finer neighbour's sample
   differ by up to the field's error — the sample is the exact distance);
4. points with ``|value - iso| < w`` are kept, and so are both ends of every
   lattice edge across which the sign flips (see :func:`narrow_band`).

Lattice points on the cube's upper faces (a coordinate = 2^L) belong to no
half-open box; only a straddling leaf's closed box reaches them. The build pads
the cube by 5% per side, so at useful levels the band stays clear of the
cube's faces; at level 2 or 3 it does not, and the meshes still close (the
grid's inactive outside is +background; tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import lattice
from ..core.adf import ADF
from ..core.errors import ADFError
from .sheet_shell import export_field

#: Points are gathered within this x the band's width, then filtered again after
#: :func:`_use_stored_samples`. 1: a T-junction point whose interpolant lies just outside the band
#: while its stored sample lies just inside is left out — harmless at the band's outer edge, which
#: the zero level never touches — and the points to test for sign flips stay few (measured on the
#: level-9 bunny: 1.5 spent 2.6 s of 11.6 s on them).
PREFILTER_SLACK = 1.0
#: Lattice points evaluated per chunk (bounds the (K, s^3) temporaries: ~100 MB).
CHUNK_POINTS = 4_000_000


@dataclass
class Band:
    """Lattice points of an ADF near a level.

    Attributes:
        ijk: (P, 3) int32 lattice points (= voxel coordinates), sorted by sample key.
        value: (P,) float32 field value there (mesh units, not shifted by iso).
        voxel_size: the finest cell (mesh units).
        origin: (3,) float64 mesh-space position of lattice point (0, 0, 0).
        iso, width: the band is ``|value - iso| < width`` (mesh units).
    """

    ijk: np.ndarray
    value: np.ndarray
    voxel_size: float
    origin: np.ndarray
    iso: float
    width: float

    def __len__(self) -> int:
        return len(self.value)


def _weights(span: int, closed: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(s^3, 3) int64 offsets of a leaf's half-open box (``closed``: (s+1)^3, the closed box)
    and their (., 8) trilinear weights."""
    r = np.arange(span + 1 if closed else span, dtype=np.int64)
    off = np.stack(np.meshgrid(r, r, r, indexing="ij"), axis=-1).reshape(-1, 3)
    t = off / float(span)
    w = np.ones((len(off), 8))
    for c in range(8):
        for axis in range(3):
            w[:, c] *= t[:, axis] if lattice.CORNER_OFFSETS[c, axis] else 1.0 - t[:, axis]
    return off, w


def candidate_leaves(adf: ADF, iso: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Leaves that may hold band points: ``(indices (K,) int64, crosses (K,) bool)``.

    A leaf qualifies when its corner range meets ``[iso - width, iso + width]``;
    ``crosses`` marks those whose corners straddle ``iso`` (they may hold a
    sign change with large values on both sides: a cap over a scan's hole).
    """
    corners = adf.leaf_corner_values()
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    index = np.flatnonzero((lo < iso + width) & (hi > iso - width))
    return index, (lo[index] < iso) & (hi[index] > iso)


def narrow_band(adf: ADF, iso: float = 0.0, half_width: float = 3.0) -> Band:
    """The lattice points with ``|value - iso| < half_width * finest_cell``, plus both ends of
    every lattice edge across which the field changes sign with respect to ``iso``.

    The second set is what closes open scans: across a cap over a hole the
    winding-number sign flips while ``|d|`` (the distance to the hole's rim)
    stays large, so no point there is near ``iso`` in value; without those
    points the band would have a hole exactly where the cap is. A mesher
    places the cap half-way between them (their values clamp to the background).

    Args:
        adf: the field (sheet leaves: read with a one-voxel shell, :func:`.sheet_shell.export_field`).
        iso: the level (mesh units).
        half_width: band half-width in finest cells (> 0).

    Returns:
        a :class:`Band`; empty (P = 0) when the field never comes that close to ``iso``.
    """
    adf = export_field(adf)  # sheets: a shell a voxel can hold (export/sheet_shell.py)
    h = adf.finest_cell
    width = float(half_width) * h
    # Gathered with some slack: a stored sample may differ from its coarse leaf's interpolant.
    gather = PREFILTER_SLACK * width
    leaves, crosses = candidate_leaves(adf, iso, gather)
    levels = adf.leaf_level[leaves]
    if len(levels) and (1 << (adf.max_level - int(levels.min()))) ** 3 > CHUNK_POINTS:
        raise ADFError(
            f"a level-{int(levels.min())} leaf of this level-{adf.max_level} ADF lies at the iso level: it is too "
            "coarse there to be sampled on the finest lattice (a build stopped by its memory budget?); "
            "rebuild with a larger budget or a lower max level"
        )
    ijk_parts, value_parts, owned_parts = [], [], []
    for level in np.unique(levels):
        span = 1 << (adf.max_level - int(level))
        for closed in (False, True):
            # Leaves that straddle the level give their closed box: a sign change on the edge to
            # a point of a neighbour that is itself far from the level in value is still seen.
            off, w = _weights(span, closed)
            owned_off = np.all(off < span, axis=1)
            of_level = np.flatnonzero((levels == level) & (crosses == closed))
            per_chunk = max(1, CHUNK_POINTS // len(off))
            for start in range(0, len(of_level), per_chunk):
                pick = of_level[start:start + per_chunk]
                chunk = leaves[pick]
                corners = adf.sample_value[adf.leaf_corner[chunk]].astype(np.float64)  # (K, 8)
                values = corners @ w.T  # (K, s^3)
                base = adf.leaf_coord[chunk] * span  # (K, 3)
                keep = np.abs(values - iso) < gather
                if closed:
                    keep |= _flips_in_box(values > iso, span + 1)
                k_idx, o_idx = np.nonzero(keep)
                ijk_parts.append(base[k_idx] + off[o_idx])
                value_parts.append(values[k_idx, o_idx])
                owned_parts.append(owned_off[o_idx])
    if not ijk_parts:
        return Band(ijk=np.zeros((0, 3), np.int32), value=np.zeros(0, np.float32), voxel_size=h,
                    origin=adf.origin.copy(), iso=float(iso), width=width)
    ijk = np.concatenate(ijk_parts)
    value = np.concatenate(value_parts)
    keys, ijk, value = _distinct(ijk, value, np.concatenate(owned_parts), adf.max_level)
    _use_stored_samples(adf, keys, value)
    inside = np.abs(value - iso) < width
    far = np.flatnonzero(~inside)
    inside[far[_flips_to_any(adf, keys, ijk[far], value > iso, value[far] > iso)]] = True
    return Band(ijk=ijk[inside].astype(np.int32), value=value[inside].astype(np.float32), voxel_size=h,
                origin=adf.origin.copy(), iso=float(iso), width=width)


def _flips_in_box(above: np.ndarray, n: int) -> np.ndarray:
    """(K, n^3) bool: points of each leaf's closed box (an n^3 grid) with a 6-neighbour in the box on the
    other side of the level — the ends of the lattice edges a cap crosses."""
    grid = above.reshape(-1, n, n, n)
    out = np.zeros_like(grid)
    for axis in (1, 2, 3):
        a = [slice(None)] * 4
        b = [slice(None)] * 4
        a[axis], b[axis] = slice(1, None), slice(None, -1)
        flip = grid[tuple(a)] != grid[tuple(b)]
        out[tuple(a)] |= flip
        out[tuple(b)] |= flip
    return out.reshape(above.shape)


def _distinct(ijk, value, owned, max_level):
    """``(keys, ijk, value)`` sorted by key, one entry per lattice point: the owning leaf's value
    (its half-open box) where there is one."""
    keys = lattice.sample_keys(ijk, max_level)
    order = np.argsort(keys * 2 + (~owned), kind="stable")  # owner's entry first; keys < 2^37
    first = np.r_[True, keys[order][1:] != keys[order][:-1]]
    pick = order[first]
    return keys[pick], ijk[pick], value[pick]


def _flips_to_any(adf: ADF, sorted_keys, points, above_all, above) -> np.ndarray:
    """(Q,) bool: which of ``points`` (Q, 3) have a 6-neighbour among all the gathered points
    (``sorted_keys``, ``above_all``) on the other side of the level.

    The in-box test (:func:`_flips_in_box`) sees the edges inside a straddling leaf's closed box;
    this one also sees an edge whose far end a neighbouring leaf owns with a different sign (a
    T-junction where the coarse interpolant and the finer sample disagree). Only the few points far
    from the level in value need it: the others are in the band anyway.
    """
    out = np.zeros(len(points), dtype=bool)
    if len(points) == 0:
        return out
    n = 1 << adf.max_level
    for axis in range(3):
        for step in (-1, 1):
            nb = points.copy()
            nb[:, axis] += step
            valid = (nb[:, axis] >= 0) & (nb[:, axis] <= n)
            k = lattice.sample_keys(np.clip(nb, 0, n), adf.max_level)
            pos = np.minimum(np.searchsorted(sorted_keys, k), len(sorted_keys) - 1)
            found = valid & (sorted_keys[pos] == k)
            out |= found & (above_all[pos] != above)
    return out


def _use_stored_samples(adf: ADF, keys: np.ndarray, value: np.ndarray) -> None:
    """Replace, in place, the value of every point that is a stored sample by that sample."""
    pos = np.searchsorted(adf.sample_key, keys)
    pos = np.minimum(pos, len(adf.sample_key) - 1)
    hit = adf.sample_key[pos] == keys
    value[hit] = adf.sample_value[pos[hit]]
