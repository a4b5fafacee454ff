"""Connected components of an undirected graph given as edge arrays (mesh parts, fans).

One implementation for the core (sheet parts) and the exports (manifold checks):
scipy's where it is installed, numpy alone where it is not (the Blender
extension ships no scipy, see :mod:`.libigl`).
"""

from __future__ import annotations

import numpy as np


def connected_labels(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) int64: for each node of the undirected graph with edges ``a[i] - b[i]``, its component's smallest node.

    scipy's ``connected_components`` where scipy is installed; otherwise (the
    Blender extension ships no scipy, see ``adf_addon/core/libigl.py``) the
    same labels in numpy: roots hooked to the smaller root across every edge
    that still joins two, then every node pointed at its root, until no edge does.
    """
    a, b = np.asarray(a, dtype=np.int64).ravel(), np.asarray(b, dtype=np.int64).ravel()
    try:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components
    except ImportError:
        return connected_labels_numpy(n, a, b)
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    smallest = np.full(int(label.max(initial=-1)) + 1, n, dtype=np.int64)
    np.minimum.at(smallest, label, np.arange(n, dtype=np.int64))
    return smallest[label]


def connected_labels_numpy(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`connected_labels` in numpy alone (int64 edge arrays)."""
    parent = np.arange(n, dtype=np.int64)
    while True:
        ra, rb = parent[a], parent[b]
        joins = ra != rb
        if not joins.any():
            return parent
        a, b, ra, rb = a[joins], b[joins], ra[joins], rb[joins]
        np.minimum.at(parent, np.maximum(ra, rb), np.minimum(ra, rb))  # parent[i] <= i: never a cycle
        while True:  # every node to its root
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            parent = grand
