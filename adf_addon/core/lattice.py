"""Integer addressing of octree cells and corner samples.

An ADF of depth ``L`` lives on the integer lattice ``{0 .. 2^L}^3`` of its
finest level. A cell of level ``l`` with integer coordinate ``c`` (each in
``[0, 2^l)``) spans lattice points ``c * 2^(L-l)`` to ``(c + 1) * 2^(L-l)``.

* **Sample keys** (int64) name lattice points: ``(x * (n+1) + y) * (n+1) + z``
  with ``n = 2^L``. Neighbouring cells name a shared corner by the same key, so
  each distinct point is evaluated and stored once.
* **Morton codes** (int64) interleave the bits of a finest-level cell
  coordinate. Leaves in depth-first order cover consecutive Morton ranges, so
  the leaf holding a point is one ``searchsorted`` away, and the whole octree
  is determined by the sequence of leaf levels alone.

With ``L <= 12`` both fit in int64 (4097^3 < 2^37, 8^12 = 2^36).
"""

from __future__ import annotations

import numpy as np

#: (8, 3) int64 corner offsets; corner index = dx + 2*dy + 4*dz.
CORNER_OFFSETS = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=np.int64)
#: (27, 3) int64 points of a cell's 3x3x3 half-cell grid, index a + 3b + 9c (so (3, 3, 3) is z, y, x):
#: its 8 corners (no coordinate 1) and its 19 test points (centre, face centres, edge midpoints).
GRID27 = np.array([[a, b, c] for c in range(3) for b in range(3) for a in range(3)], dtype=np.int64)


def sample_keys(lattice: np.ndarray, max_level: int) -> np.ndarray:
    """(...,) int64 keys of (..., 3) integer lattice points of an ADF of depth ``max_level``."""
    n1 = (1 << max_level) + 1
    lat = np.asarray(lattice, dtype=np.int64)
    return (lat[..., 0] * n1 + lat[..., 1]) * n1 + lat[..., 2]


def lattice_of_keys(keys: np.ndarray, max_level: int) -> np.ndarray:
    """(..., 3) int64 lattice points of int64 sample ``keys`` (inverse of :func:`sample_keys`)."""
    n1 = (1 << max_level) + 1
    k = np.asarray(keys, dtype=np.int64)
    z = k % n1
    y = (k // n1) % n1
    x = k // (n1 * n1)
    return np.stack([x, y, z], axis=-1)


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """Insert two zero bits between each of the low 21 bits of uint64 ``v``."""
    v = v.astype(np.uint64) & np.uint64(0x1FFFFF)
    v = (v | (v << np.uint64(32))) & np.uint64(0x1F00000000FFFF)
    v = (v | (v << np.uint64(16))) & np.uint64(0x1F0000FF0000FF)
    v = (v | (v << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
    v = (v | (v << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
    v = (v | (v << np.uint64(2))) & np.uint64(0x1249249249249249)
    return v


def _compact_bits(v: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_spread_bits`."""
    v = v.astype(np.uint64) & np.uint64(0x1249249249249249)
    v = (v | (v >> np.uint64(2))) & np.uint64(0x10C30C30C30C30C3)
    v = (v | (v >> np.uint64(4))) & np.uint64(0x100F00F00F00F00F)
    v = (v | (v >> np.uint64(8))) & np.uint64(0x1F0000FF0000FF)
    v = (v | (v >> np.uint64(16))) & np.uint64(0x1F00000000FFFF)
    v = (v | (v >> np.uint64(32))) & np.uint64(0x1FFFFF)
    return v


def morton_encode(coords: np.ndarray) -> np.ndarray:
    """(...,) int64 Morton codes of (..., 3) non-negative integer cell coordinates (x lowest bit)."""
    c = np.asarray(coords, dtype=np.int64)
    m = _spread_bits(c[..., 0]) | (_spread_bits(c[..., 1]) << np.uint64(1)) | (_spread_bits(c[..., 2]) << np.uint64(2))
    return m.astype(np.int64)


def morton_decode(codes: np.ndarray) -> np.ndarray:
    """(..., 3) int64 cell coordinates of int64 Morton ``codes``."""
    m = np.asarray(codes, dtype=np.int64).astype(np.uint64)
    return np.stack(
        [_compact_bits(m), _compact_bits(m >> np.uint64(1)), _compact_bits(m >> np.uint64(2))], axis=-1
    ).astype(np.int64)


def key_bits(max_level: int) -> int:
    """Bits a sample key of an ADF of depth ``max_level`` needs (keys < (2^L + 1)^3)."""
    n1 = (1 << max_level) + 1
    return int(n1**3 - 1).bit_length()


def unique_keys(keys: np.ndarray, bits: int, overwrite: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distinct values of non-negative int64 ``keys`` (F,) below ``2^bits``, like ``np.unique`` with
    ``return_index`` and ``return_inverse``.

    Returns ``(unique (U,) sorted, first (U,) int64 index of each value's first
    occurrence, inverse (F,) int32, int64 past 2^31 keys)``. One plain sort of packed ``key << b | i``
    words (b the bits of an index) where they fit in 63 bits: several times
    faster than the stable argsort ``np.unique`` needs for ``return_index``.
    ``overwrite``: ``keys`` (int64, contiguous) may be used as the work array.
    """
    keys = np.asarray(keys, dtype=np.int64).reshape(-1)
    f = len(keys)
    ib = max(1, (f - 1).bit_length())
    index = np.int32 if f < 2**31 else np.int64  # (the inverse of a build's keys: half the memory)
    if bits + ib <= 63:
        # In place where possible: these arrays are the build's largest temporaries.
        ordered = np.left_shift(keys, ib, out=keys if overwrite else None)
        ordered |= np.arange(f, dtype=np.int64)
        ordered.sort()
        pos = ordered & ((1 << ib) - 1)
        ordered >>= ib
    else:
        pos = np.argsort(keys, kind="stable")
        ordered = keys[pos]
    new = np.empty(f, dtype=bool)
    new[:1] = True
    np.not_equal(ordered[1:], ordered[:-1], out=new[1:])
    rank = np.cumsum(new, dtype=index)
    rank -= 1
    inverse = np.empty(f, dtype=index)
    inverse[pos] = rank
    return ordered[new], pos[new], inverse


def argsort_distinct(codes: np.ndarray, bits: int) -> np.ndarray:
    """(F,) int64 permutation sorting distinct non-negative int64 ``codes`` (F,) below ``2^bits``.

    The codes are distinct, so every sort gives this one order; packed
    ``code << b | i`` words are sorted by value where they fit in 63 bits
    (faster than an argsort).
    """
    codes = np.asarray(codes, dtype=np.int64).reshape(-1)
    f = len(codes)
    ib = max(1, (f - 1).bit_length())
    if bits + ib <= 63:
        return np.sort((codes << ib) | np.arange(f, dtype=np.int64)) & ((1 << ib) - 1)
    return np.argsort(codes)


def corner_keys(level: np.ndarray, coord: np.ndarray, max_level: int) -> np.ndarray:
    """(N, 8) int64 sample keys of the corners of cells (``level`` (N,), ``coord`` (N, 3)), corner order.

    A cell's key plus its span times one constant per corner: no (N, 8, 3) temporary.
    """
    span = np.left_shift(np.int64(1), max_level - np.asarray(level, dtype=np.int64))
    low = sample_keys(np.asarray(coord, dtype=np.int64) * span[:, None], max_level)
    keys = span[:, None] * sample_keys(CORNER_OFFSETS, max_level)[None, :]
    keys += low[:, None]  # in place: (N, 8) is a build's largest array
    return keys


def corner_lattice(level: np.ndarray, coord: np.ndarray, max_level: int) -> np.ndarray:
    """(N, 8, 3) int64 lattice points of the corners of cells (``level`` (N,), ``coord`` (N, 3))."""
    span = (np.int64(1) << (max_level - np.asarray(level, dtype=np.int64)))[:, None, None]
    return (np.asarray(coord, dtype=np.int64)[:, None, :] + CORNER_OFFSETS[None]) * span


def distinct_corners(level: np.ndarray, coord: np.ndarray, max_level: int, return_first: bool = False):
    """Distinct corners of cells (``level`` (N,), ``coord`` (N, 3)).

    Returns ``(keys, corner)``: (S,) int64 sorted sample keys and (N, 8) int32
    index of each cell corner into ``keys``; with ``return_first`` also (S,)
    int64 the first flat index (cell * 8 + corner) naming each key.
    """
    keys = corner_keys(level, coord, max_level)
    unique, first, inverse = unique_keys(keys, key_bits(max_level), overwrite=True)
    corner = inverse.reshape(-1, 8).astype(np.int32, copy=False)
    return (unique, corner, first) if return_first else (unique, corner)
