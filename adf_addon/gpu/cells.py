"""Every cell of an ADF's octree, interior and leaf, addressed by (level, coordinate).

The ADF stores only its leaves. The GPU walks the tree by looking cells up by
``(level, c)``, so the interior cells are recovered here: the ancestors at level
``l`` of the leaves deeper than ``l`` are the distinct Morton prefixes of their
starts. The tree is full (each interior cell has 8 children), which is what
makes the GPU's "absent -> go up, interior -> go down" walk terminate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import lattice
from ..core.adf import ADF


@dataclass(frozen=True)
class Cells:
    """All octree cells, leaves first (in leaf order) then interior cells by level.

    Attributes:
        level: (M,) int64 cell level.
        coord: (M, 3) int64 cell coordinate at its own level (each in 0..2^level-1).
        payload: (M,) int64 leaf index (>= 0) of a leaf; for an interior cell ``-next``, the level the
            QUERY descends to: the child level ``level + 1``, or with jump hints the shallowest leaf
            level of the cell's subtree (every cell down to that level exists on the way to the leaf,
            so the jump never lands on an absent cell).
    """

    level: np.ndarray
    coord: np.ndarray
    payload: np.ndarray

    def __len__(self) -> int:
        return int(len(self.level))


def interior_cells(adf: ADF, level: int) -> tuple[np.ndarray, np.ndarray]:
    """Interior cells of ``level`` in Morton order: (K, 3) int64 coordinates and (K,) int64
    shallowest leaf level of each one's subtree."""
    deeper = np.flatnonzero(adf.leaf_level > level)
    # Leaves are in Morton order, so the leaves of one subtree are a contiguous run of equal prefixes.
    prefixes = adf.leaf_start[deeper] >> (3 * (adf.max_level - level))
    prefix, first = np.unique(prefixes, return_index=True)
    shallowest = np.minimum.reduceat(adf.leaf_level[deeper].astype(np.int64), first) if len(first) else first
    return lattice.morton_decode(prefix), shallowest


def all_cells(adf: ADF, min_level: int = 0, jump_hints: bool = False) -> Cells:
    """Every cell of level >= ``min_level``: the leaves, then the interior cells level by level.

    ``jump_hints``: interior payloads name the subtree's shallowest leaf level instead of the child level.
    """
    keep = adf.leaf_level >= min_level
    levels = [adf.leaf_level[keep].astype(np.int64)]
    coords = [adf.leaf_coord[keep]]
    payloads = [np.flatnonzero(keep).astype(np.int64)]
    for level in range(min_level, adf.max_level):
        c, shallowest = interior_cells(adf, level)
        levels.append(np.full(len(c), level, dtype=np.int64))
        coords.append(c)
        payloads.append(-(shallowest if jump_hints else np.full(len(c), level + 1, dtype=np.int64)))
    return Cells(np.concatenate(levels), np.concatenate(coords).reshape(-1, 3), np.concatenate(payloads))
