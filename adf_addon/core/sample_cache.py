"""Exact signed distances on an ADF's finest lattice, each point evaluated once.

Neighbouring cells share corners and a cell's test points become its
children's corners, so the builder asks for many points more than once; the
cache keys them on the integer lattice (see :mod:`.lattice`) and sends only
new points to the distance oracle.
"""

from __future__ import annotations

import time

import numpy as np

from . import lattice
from .distance import SignedDistance


class SampleCache:
    """Sorted ``keys`` (K,) int64 with their signed distances ``values`` (K,) float64."""

    def __init__(self, distance: SignedDistance, origin: np.ndarray, step: float, max_level: int):
        self.distance = distance
        self.origin = origin
        self.step = step
        self.max_level = max_level
        self.keys = np.empty(0, dtype=np.int64)
        self.values = np.empty(0, dtype=np.float64)
        #: Seconds spent in the distance oracle.
        self.seconds = 0.0

    def __len__(self) -> int:
        return len(self.keys)

    def get(self, lattice_points: np.ndarray, progress=None) -> np.ndarray:
        """Signed distances (float64) at integer ``lattice_points`` (..., 3); same leading shape."""
        shape = lattice_points.shape[:-1]
        keys = lattice.sample_keys(lattice_points, self.max_level).ravel()
        unique, inverse = np.unique(keys, return_inverse=True)
        pos = np.searchsorted(self.keys, unique)
        known = pos < len(self.keys)
        known[known] = self.keys[pos[known]] == unique[known]
        missing = unique[~known]
        if len(missing):
            lat = lattice.lattice_of_keys(missing, self.max_level)
            # Morton order keeps consecutive queries close in space: libigl's tree
            # traversals then share cache lines (about 10% faster than key order).
            order = np.argsort(lattice.morton_encode(lat), kind="stable")
            t0 = time.perf_counter()
            new_values = np.empty(len(missing))
            new_values[order] = self.distance.signed(self.origin + lat[order] * self.step, progress=progress)
            self.seconds += time.perf_counter() - t0
            keys_all = np.concatenate([self.keys, missing])
            values_all = np.concatenate([self.values, new_values])
            order = np.argsort(keys_all, kind="stable")
            self.keys, self.values = keys_all[order], values_all[order]
            pos = np.searchsorted(self.keys, unique)
        return self.values[pos][inverse].reshape(shape)

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Values of keys known to be cached."""
        return self.values[np.searchsorted(self.keys, keys)]
