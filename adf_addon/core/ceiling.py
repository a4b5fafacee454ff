"""A max level that varies across the build's cube: how deep each region may refine.

A plain build stops every cell at ``max_level``. Build ADFs for View wants more: a long object seen from
one end needs fine cells near the camera and coarse ones far away or out of view. A :class:`LevelCeiling`
is a coarse grid of levels over the build's cubic domain, chosen by the planning layer
(:mod:`adf_addon.planning.view_ceiling`); the builder lets a cell split only while its level is below the
largest ceiling among the grid cells its box overlaps (so a cell straddling a fine and a coarse region
refines as the fine one: the ceiling is never lowered by a neighbour). A region k levels below the
deepest also splits at ``THRESHOLD_GROWTH**k`` times the build's threshold (:meth:`LevelCeiling.threshold_scale`):
it is planned to allow that much more error, and without it the far regions would refine to their ceiling
everywhere for a threshold meant for the nearest one. The threshold report follows (``threshold.leaf_thresholds``).

Cells and grid cells are both dyadic: a cell of level ``l >= g`` (``g`` the grid's level) lies in one grid
cell, a coarser one covers a ``2**(g - l)`` block of them, whose maximum a max-pyramid gives in one lookup.
No bpy, no GL; the ceiling is saved with the ADF (``level_ceiling``, :meth:`.adf.ADF.stored_arrays`), so a
new view can *refine* it (:func:`.rebuild.refine`) rather than rebuild it.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from .errors import ParameterError
from .tolerance import tol

#: The finest grid a ceiling may have (64**3 bytes: 256 KiB).
MAX_GRID_LEVEL = 6
#: A region whose ceiling is k levels below the deepest splits at this**k times the build's threshold.
THRESHOLD_GROWTH = 2.0


class LevelCeiling:
    """Per-region max levels over a build's cube.

    Args:
        levels: (n, n, n) integer levels indexed ``[x, y, z]`` like cell coordinates, ``n = 2**g``
            with ``g <= MAX_GRID_LEVEL``, each in ``0..tol.max_level_ceiling``.

    Raises:
        ParameterError: on any other shape or value.
    """

    def __init__(self, levels):
        a = np.asarray(levels)
        if a.ndim != 3 or len(set(a.shape)) != 1 or a.shape[0] < 1 or a.shape[0] & (a.shape[0] - 1):
            raise ParameterError(f"a level ceiling is an (n, n, n) grid with n a power of two, got {a.shape}")
        g = int(a.shape[0]).bit_length() - 1
        if g > MAX_GRID_LEVEL:
            raise ParameterError(f"a level ceiling's grid is at most {1 << MAX_GRID_LEVEL}^3, got {a.shape[0]}^3")
        if a.dtype.kind not in "iu" or a.size == 0 or a.min() < 0 or a.max() > tol.max_level_ceiling:
            raise ParameterError(f"level ceiling values must be integers in 0..{tol.max_level_ceiling}")
        self.levels = np.ascontiguousarray(a, dtype=np.uint8)
        self.levels.flags.writeable = False
        self.grid_level = g

    @classmethod
    def uniform(cls, level: int, grid_level: int = 0) -> LevelCeiling:
        """The plain build's ceiling: ``level`` everywhere."""
        n = 1 << grid_level
        return cls(np.full((n, n, n), int(level), dtype=np.uint8))

    @property
    def max_level(self) -> int:
        """The deepest level anywhere (the build's lattice depth)."""
        return int(self.levels.max())

    @cached_property
    def _pyramid(self) -> list:
        """``[m_0, ..., m_g]``: ``m_k`` (2**k,)*3 the grid's maximum over each level-``k`` block."""
        out = [self.levels]
        while out[0].shape[0] > 1:
            h = out[0].shape[0] // 2
            out.insert(0, out[0].reshape(h, 2, h, 2, h, 2).max(axis=(1, 3, 5)))
        return out

    def at(self, level: int, coords: np.ndarray) -> np.ndarray:
        """(m,) int64: the ceiling of cells of ``level`` with integer ``coords`` (m, 3): the largest over their box."""
        g = self.grid_level
        k = min(int(level), g)
        c = np.asarray(coords, dtype=np.int64) >> max(int(level) - g, 0)
        m = self._pyramid[k]
        return m[c[:, 0], c[:, 1], c[:, 2]].astype(np.int64)

    def may_split(self, level: int, coords: np.ndarray) -> np.ndarray:
        """(m,) bool: may cells of ``level`` at ``coords`` (m, 3) still split?"""
        return int(level) < self.at(level, coords)

    def threshold_scale(self, local_ceiling) -> np.ndarray:
        """The factor on the build's threshold of cells whose ceiling is ``local_ceiling`` (array of levels):
        :data:`THRESHOLD_GROWTH` per level below the deepest. The error a level can reach grows that fast
        per coarser level at kinks and open rims (the trade-off model's rate), and a region planned k levels
        coarser is allowed that much more error, so its threshold keeps the ratio the deepest region has."""
        return THRESHOLD_GROWTH ** (self.max_level - np.asarray(local_ceiling, dtype=np.float64))

    def at_leaves(self, leaf_level: np.ndarray, leaf_coord: np.ndarray) -> np.ndarray:
        """(N,) int64: :meth:`at` for leaves of mixed levels (levels (N,), coords (N, 3)), one lookup per level."""
        out = np.empty(len(leaf_level), dtype=np.int64)
        for level in np.unique(leaf_level):
            idx = np.flatnonzero(leaf_level == level)
            out[idx] = self.at(int(level), leaf_coord[idx])
        return out

    def capped(self, leaf_level: np.ndarray, leaf_coord: np.ndarray) -> np.ndarray:
        """(N,) bool: leaves (levels (N,), coords (N, 3)) at their ceiling (where a plain build's max level
        would be): the ones the threshold report checks."""
        return leaf_level >= self.at_leaves(leaf_level, leaf_coord)

    def changes_from(self, other: LevelCeiling) -> LevelCeiling:
        """1 on the grid cells (of the finer grid) where the two ceilings differ, 0 elsewhere: its :meth:`at` is 0
        exactly for the boxes over which they agree."""
        a, b = _common_grid(self, other)
        return LevelCeiling((a != b).astype(np.uint8))

    def __eq__(self, other) -> bool:
        if not isinstance(other, LevelCeiling):
            return NotImplemented
        a, b = _common_grid(self, other)
        return bool(np.array_equal(a, b))

    __hash__ = None

    def summary(self) -> dict:
        """JSON-able facts (``info["level_ceiling"]``): grid level, the levels used and their volume shares."""
        values, counts = np.unique(self.levels, return_counts=True)
        shares = {str(int(v)): float(c / self.levels.size) for v, c in zip(values, counts, strict=True)}
        return {"grid_level": self.grid_level, "max_level": self.max_level, "min_level": int(values.min()),
                "volume_by_level": shares}


def _common_grid(a: LevelCeiling, b: LevelCeiling) -> tuple[np.ndarray, np.ndarray]:
    """Both grids upsampled to the finer one's resolution."""
    g = max(a.grid_level, b.grid_level)

    def up(c):
        r = 1 << (g - c.grid_level)
        return c.levels.repeat(r, 0).repeat(r, 1).repeat(r, 2)

    return up(a), up(b)
