"""The coarse index grid of ``layout='grid'``: one texel per cell of level G.

Texel ``(x, y, z)`` (numpy ``grid[z, y, x]``) of the (2^G)^3 RG32F texture holds
``(leaf index, leaf level)`` of the leaf covering level-G cell ``(x, y, z)``
when that leaf has level <= G, else ``(-1, -1)``: the cell is interior and
the query continues in the hash table at level G+1, which then holds only
the cells deeper than G.
"""

from __future__ import annotations

import numpy as np

from ..core import lattice
from ..core.adf import ADF
from .texture_layout import MAX_3D_SIDE

#: Default G: 64^3 texels x 8 bytes = 2 MiB, resolving most of a surface ADF's volume in one fetch.
DEFAULT_GRID_LEVEL = 6


def grid_texture(adf: ADF, grid_level: int) -> np.ndarray:
    """(n, n, n, 2) float32 index grid of level ``grid_level`` (n = 2^G), indexed [z, y, x]."""
    if not 0 <= grid_level <= adf.max_level or (1 << grid_level) > MAX_3D_SIDE:
        raise ValueError(f"grid_level must be in 0..min(max_level, 11), got {grid_level}")
    n = 1 << grid_level
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    coord = np.stack([x, y, z], axis=-1).reshape(-1, 3).astype(np.int64)
    start = lattice.morton_encode(coord << (adf.max_level - grid_level))
    leaf = np.searchsorted(adf.leaf_start, start, side="right") - 1
    level = adf.leaf_level[leaf].astype(np.int64)
    coarse = level <= grid_level
    out = np.full((len(coord), 2), -1.0, dtype=np.float32)
    out[coarse, 0] = leaf[coarse]
    out[coarse, 1] = level[coarse]
    return out.reshape(n, n, n, 2)
