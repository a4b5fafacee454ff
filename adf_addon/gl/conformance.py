"""Points that stress a GPU reconstruction: leaf corners, edges and faces of every level (pure numpy).

The points are in u space and exactly representable in float32 (dyadic
coordinates for the snapped axes), so the GPU and a CPU reference see the
same leaf choice at the discontinuities between leaves of different levels.
"""

from __future__ import annotations

import numpy as np

from ..core.adf import ADF


def boundary_points(adf: ADF, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 3) float32 u-space points: for every level present, equal shares on random leaves of it.

    Each leaf point has 0, 1 or 2 free (random) axes — a corner, an edge or a
    face point — and the other axes snapped to the leaf's faces; one extra
    share is uniform in the cube.
    """
    levels = np.unique(adf.leaf_level)
    share = n // (len(levels) + 1)
    parts = []
    for level in levels:
        leaves = rng.choice(np.flatnonzero(adf.leaf_level == level), share)
        cell = 1.0 / (1 << int(level))
        t = rng.random((share, 3))
        free = rng.integers(0, 3, share)  # 0 corner, 1 edge, 2 face
        order = np.argsort(rng.random((share, 3)), axis=1)  # random axis order per point
        snapped = np.arange(3)[None, :] >= free[:, None]  # the last (3 - free) axes of the order
        mask = np.zeros((share, 3), dtype=bool)
        np.put_along_axis(mask, order, snapped, axis=1)
        t[mask] = rng.integers(0, 2, int(mask.sum()))
        parts.append((adf.leaf_coord[leaves] + t) * cell)
    parts.append(rng.random((n - share * len(levels), 3)))
    return np.concatenate(parts).astype(np.float32)


def dyadic_twin(adf: ADF) -> ADF:
    """The same octree and samples on the cube [0, 1]^3 (origin 0, size 1).

    Its mesh coordinates *are* u coordinates, so the CPU reference locates a
    float32 u point exactly as the GPU does (no rounding in ``origin + u * size``).
    Distances are unchanged (still the original's mesh units); gradients are
    the original's times ``adf.size``.
    """
    return ADF(origin=np.zeros(3), size=1.0, max_level=adf.max_level, kind=adf.kind,
               leaf_level=adf.leaf_level, sample_value=adf.sample_value,
               sheet_leaf=adf.sheet_leaf, sheet_mask=adf.sheet_mask, sheet_half=adf.sheet_half,
               rim_leaf=adf.rim_leaf, rim_value=adf.rim_value, rim_code=adf.rim_code)
