"""Line geometry of an ADF's octree (seed Fig. 4.1a), pure numpy, for any host.

Every leaf contributes its 12 edges; edges shared exactly by neighbouring
leaves of the same level are emitted once. Coarse edges that run along finer
ones are kept (they carry the coarser level's colour).
"""

from __future__ import annotations

import numpy as np

from ..core import lattice
from ..core.adf import ADF

#: (12, 2) corner indices (corner = dx + 2dy + 4dz) of a cube's edges.
CUBE_EDGES = np.array(
    [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]], dtype=np.int64
)


def octree_edges(adf: ADF, min_level: int = 0, max_level: int | None = None):
    """Edges of the leaves with ``min_level <= level <= max_level``.

    Returns:
        ``(positions, levels)``: (2E, 3) float32 u-space end points (pairs) and
        (2E,) float32 level of each end point's leaf.
    """
    top = adf.max_level if max_level is None else int(max_level)
    keep = (adf.leaf_level >= min_level) & (adf.leaf_level <= top)
    level = adf.leaf_level[keep].astype(np.int64)
    corners = lattice.corner_lattice(level, adf.leaf_coord[keep], adf.max_level)  # (N, 8, 3) int64
    a = corners[:, CUBE_EDGES[:, 0]].reshape(-1, 3)
    b = corners[:, CUBE_EDGES[:, 1]].reshape(-1, 3)
    edge_level = np.repeat(level, len(CUBE_EDGES))
    keys = np.stack([lattice.sample_keys(a, adf.max_level), lattice.sample_keys(b, adf.max_level)], axis=1)
    _, first = np.unique(keys, axis=0, return_index=True)
    first.sort()
    n = float(1 << adf.max_level)
    positions = np.stack([a[first], b[first]], axis=1).reshape(-1, 3) / n
    levels = np.repeat(edge_level[first], 2)
    return positions.astype(np.float32), levels.astype(np.float32)
