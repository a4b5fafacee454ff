"""The builder's crossing test on a finished ADF: which leaves can hold the surface.

Its own module because both the builder (:mod:`.build`) and the threshold
rule (:mod:`.threshold`, which the builder imports) need it: a leaf crosses
when a corner sign changes or its smallest |corner| is within half its
diagonal (d is 1-Lipschitz, so a farther leaf cannot hold the surface).
"""

from __future__ import annotations

import numpy as np


def leaf_crossing(adf) -> np.ndarray:
    """(N,) bool: the builder's crossing test applied to every leaf of ``adf``."""
    half_diag = np.sqrt(3.0) / 2.0 * adf.finest_cell * np.left_shift(1, adf.max_level - adf.leaf_level.astype(np.int64))
    # min and max of float32 values are the float32 of the float64 ones: reduce first, widen (N,) only.
    values = adf.leaf_corner_values()
    # Over the 8 columns, not along the short rows (3x faster); float32 min and max are exact.
    columns = [values[:, c] for c in range(8)]
    low, high = np.minimum.reduce(columns), np.maximum.reduce(columns)
    return np.maximum(low.astype(np.float64), -high.astype(np.float64)) <= half_diag


def crossing_boxes(adf) -> tuple[np.ndarray, np.ndarray]:
    """``(lo (K, 3) float64, edge (K,) float64)``: the boxes of the K leaves that can hold the surface."""
    leaf = np.flatnonzero(leaf_crossing(adf))
    edge = adf.finest_cell * np.left_shift(np.int64(1), adf.max_level - adf.leaf_level[leaf].astype(np.int64))
    return adf.origin + adf.leaf_coord[leaf] * edge[:, None], edge
