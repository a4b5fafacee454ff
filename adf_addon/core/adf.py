"""The ADF noun: a linear octree of leaves with shared corner samples.

What is stored (and saved) is deliberately small:

* ``leaf_level`` (N,) uint8 — the level of every leaf, in depth-first
  (Morton) order. This sequence alone determines the octree: leaf ``i``
  covers finest-level Morton codes ``[start_i, start_i + 8^(L - level_i))``
  with ``start`` the running sum of those spans.
* ``sample_value`` (S,) float32 — the signed distance at every distinct leaf
  corner, ordered by sample key (see :mod:`.lattice`).
* the domain: ``origin`` (3,) float64 and ``size`` (float) of the cube, and
  ``max_level`` L, the depth of the lattice.

Everything a query needs (leaf coordinates, corner indices, sample lattice
points) is derived once, vectorised, on first use and cached. Derived arrays
are never saved, so a file cannot hold an inconsistent copy of them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import lattice
from .errors import StorageError

KINDS = ("global", "boundary", "surface")
#: Floats per rim leaf (:mod:`.rims`): ``x``, ``e1``, ``e2`` at its 8 corners.
RIM_VALUES = 24
#: Bits of a rim leaf's code: a closed part reaches it (the tracer keeps the plain term); its outline is
#: ``min(e1, e2)`` (a concave vertex), else ``max``.
MIXED, CONCAVE = 1, 2


@dataclass(eq=False)
class ADF:
    """An adaptively sampled distance field.

    Attributes:
        origin: (3,) float64 minimum corner of the cubic domain (mesh units).
        size: edge length of the cube (mesh units), > 0.
        max_level: depth L of the lattice (leaves have level <= L).
        kind: one of :data:`KINDS`.
        leaf_level: (N,) uint8 leaf levels in depth-first order.
        sample_value: (S,) float32 signed distances at distinct corners, sorted by key.
        params: the build parameters (JSON-able dict).
        info: build facts (JSON-able dict): timings, queries, error estimates.
    """

    origin: np.ndarray
    size: float
    max_level: int
    kind: str
    leaf_level: np.ndarray
    sample_value: np.ndarray
    params: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    #: Sheet leaves (:mod:`.sheets`): (K,) int32 ascending leaf indices and (K,) uint8 side masks
    #: (bit ``c`` set: corner ``c`` lies on the back side of its sheet), and the shell's half
    #: thickness in mesh units. Empty for an ADF without sheets (and for files written before them).
    sheet_leaf: np.ndarray | None = None
    sheet_mask: np.ndarray | None = None
    sheet_half: float = 0.0
    #: Rim leaves (:mod:`.rims`): (R,) int32 ascending leaf indices, none of them a sheet leaf, and (R, 24)
    #: float32 per-corner channels: ``x`` (signed distance to the sheet's plane) at corners 0..7, then ``e1``
    #: and ``e2`` (in-plane signed distances to the outline's lines). Empty without rims (and for files
    #: written before them).
    rim_leaf: np.ndarray | None = None
    rim_value: np.ndarray | None = None
    #: (R,) uint8 bits (:data:`.rims.MIXED`: a closed part reaches the leaf, its field keeps the plain term;
    #: :data:`.rims.CONCAVE`: its outline is ``min(e1, e2)``, else ``max``).
    rim_code: np.ndarray | None = None
    #: What it was built from, for incremental rebuilds (:class:`.source.BuildSource`); None unless kept.
    source: object | None = field(default=None, repr=False)
    #: The level ceiling it was built with (:class:`.ceiling.LevelCeiling`), when it varies with position;
    #: None: ``max_level`` everywhere.
    ceiling: object | None = field(default=None, repr=False)
    #: Optional ``(leaf_coord, sample_key, leaf_corner)`` the builder already
    #: computed; seeds the caches of the derived arrays (still validated).
    derived: tuple | None = field(default=None, repr=False)

    def __post_init__(self):
        self.origin = np.asarray(self.origin, dtype=np.float64).reshape(3)
        self.size = float(self.size)
        self.max_level = int(self.max_level)
        self.leaf_level = np.ascontiguousarray(self.leaf_level, dtype=np.uint8)
        self.sample_value = np.ascontiguousarray(self.sample_value, dtype=np.float32)
        self.sheet_leaf = np.ascontiguousarray(np.zeros(0) if self.sheet_leaf is None else self.sheet_leaf,
                                               dtype=np.int32).reshape(-1)
        self.sheet_mask = np.ascontiguousarray(np.zeros(0) if self.sheet_mask is None else self.sheet_mask,
                                               dtype=np.uint8).reshape(-1)
        self.sheet_half = float(self.sheet_half)
        self.rim_leaf = np.ascontiguousarray(np.zeros(0) if self.rim_leaf is None else self.rim_leaf,
                                             dtype=np.int32).reshape(-1)
        self.rim_value = np.ascontiguousarray(np.zeros((0, RIM_VALUES)) if self.rim_value is None else self.rim_value,
                                              dtype=np.float32)
        self.rim_code = np.ascontiguousarray(np.zeros(0) if self.rim_code is None else self.rim_code,
                                              dtype=np.uint8).reshape(-1)
        if self.derived is not None:
            coord, keys, corner = self.derived
            self.__dict__["leaf_coord"] = coord
            self.__dict__["_corner_keys_and_inverse"] = (keys, corner)
            self.derived = None
        self.validate()

    # ------------------------------------------------------------------ checks
    def validate(self) -> None:
        """Raise :class:`StorageError` unless the arrays describe a valid ADF."""
        if self.kind not in KINDS:
            raise StorageError(f"unknown ADF kind {self.kind!r} (expected one of {', '.join(KINDS)})")
        if not (0 <= self.max_level <= 12):
            raise StorageError(f"max_level {self.max_level} outside 0..12")
        if not (np.all(np.isfinite(self.origin)) and np.isfinite(self.size) and self.size > 0):
            raise StorageError("domain origin/size must be finite with size > 0")
        if not self.size / (1 << self.max_level) >= np.finfo(np.float64).tiny:
            raise StorageError(f"domain size {self.size!r} is too small: its finest cell underflows")
        lv = self.leaf_level
        if lv.ndim != 1 or len(lv) == 0:
            raise StorageError("leaf_level must be a non-empty 1-D array")
        if int(lv.max()) > self.max_level:
            raise StorageError(f"leaf level {int(lv.max())} deeper than max_level {self.max_level}")
        span = self._leaf_span
        total = int(span.sum())
        if total != 8**self.max_level:
            raise StorageError(
                f"leaves cover {total} of {8**self.max_level} finest cells: the octree is truncated or corrupt"
            )
        if np.any(self.leaf_start % span):
            raise StorageError("leaf sequence is not a valid depth-first octree (misaligned leaf)")
        if self.sample_value.ndim != 1 or len(self.sample_value) != len(self.sample_key):
            raise StorageError(
                f"sample_value holds {self.sample_value.size} values but the octree has "
                f"{len(self.sample_key)} distinct corners"
            )
        if not np.all(np.isfinite(self.sample_value)):
            raise StorageError("sample_value contains NaN or infinite distances")
        self._validate_sheets()
        self._validate_rims()

    def _validate_sheets(self) -> None:
        k = len(self.sheet_leaf)
        if len(self.sheet_mask) != k:
            raise StorageError(f"sheet_mask holds {len(self.sheet_mask)} masks for {k} sheet leaves")
        if not (np.isfinite(self.sheet_half) and self.sheet_half >= 0):
            raise StorageError(f"sheet half thickness must be finite and >= 0, got {self.sheet_half!r}")
        if not k:
            return
        self._check_leaf_table(self.sheet_leaf, "sheet_leaf")
        if np.any((self.sheet_mask == 0) | (self.sheet_mask == 255)):
            raise StorageError("a sheet leaf's side mask must mix both sides (not 0 or 255)")

    def _check_leaf_table(self, leaf: np.ndarray, name: str) -> None:
        """A sparse per-leaf table's indices (non-empty) must be ascending leaf indices of this octree."""
        if leaf[0] < 0 or leaf[-1] >= self.leaf_count or np.any(np.diff(leaf) <= 0):
            raise StorageError(f"{name} must be ascending leaf indices within the octree")

    def _validate_rims(self) -> None:
        r = len(self.rim_leaf)
        if self.rim_value.shape != (r, RIM_VALUES):
            raise StorageError(f"rim_value must be ({r}, {RIM_VALUES}) for {r} rim leaves, got {self.rim_value.shape}")
        if self.rim_code.shape != (r,) or np.any(self.rim_code > MIXED | CONCAVE):
            raise StorageError(f"rim_code must hold one code 0..{MIXED | CONCAVE} per rim leaf ({r}), "
                               f"got {self.rim_code.shape}")
        if not r:
            return
        self._check_leaf_table(self.rim_leaf, "rim_leaf")
        if not np.all(np.isfinite(self.rim_value)):
            raise StorageError("rim_value contains NaN or infinite distances")
        if np.intersect1d(self.rim_leaf, self.sheet_leaf).size:
            raise StorageError("a leaf cannot be both a rim leaf and a sheet leaf")

    # ----------------------------------------------------------- derived data
    @property
    def leaf_count(self) -> int:
        return int(len(self.leaf_level))

    @property
    def sample_count(self) -> int:
        return int(len(self.sample_value))

    @property
    def finest_cell(self) -> float:
        """Edge length of a level-L cell (mesh units)."""
        return self.size / (1 << self.max_level)

    @cached_property
    def _leaf_span(self) -> np.ndarray:
        """(N,) int64 number of finest cells each leaf covers: 8^(L - level)."""
        return np.left_shift(np.int64(1), 3 * (self.max_level - self.leaf_level.astype(np.int64)))

    @cached_property
    def leaf_start(self) -> np.ndarray:
        """(N,) int64 first finest-level Morton code of each leaf (ascending)."""
        start = np.zeros(len(self.leaf_level), dtype=np.int64)
        np.cumsum(self._leaf_span[:-1], out=start[1:])
        return start

    @cached_property
    def leaf_coord(self) -> np.ndarray:
        """(N, 3) int64 cell coordinate of each leaf at its own level."""
        shift = (self.max_level - self.leaf_level.astype(np.int64))[:, None]
        return lattice.morton_decode(self.leaf_start) >> shift

    @cached_property
    def _corner_keys_and_inverse(self):
        return lattice.distinct_corners(self.leaf_level, self.leaf_coord, self.max_level)

    @property
    def sample_key(self) -> np.ndarray:
        """(S,) int64 sorted keys of the distinct leaf corners."""
        return self._corner_keys_and_inverse[0]

    @property
    def leaf_corner(self) -> np.ndarray:
        """(N, 8) int32 index into :attr:`sample_value` of each leaf corner (corner = dx + 2dy + 4dz)."""
        return self._corner_keys_and_inverse[1]

    @cached_property
    def sample_lattice(self) -> np.ndarray:
        """(S, 3) int64 lattice point of every sample."""
        return lattice.lattice_of_keys(self.sample_key, self.max_level)

    def sample_positions(self) -> np.ndarray:
        """(S, 3) float64 mesh-space position of every sample."""
        return self.origin + self.sample_lattice * self.finest_cell

    def leaf_corner_values(self, leaves: np.ndarray | None = None) -> np.ndarray:
        """(N, 8) float32 corner distances of every leaf, or (K, 8) of the ``leaves`` (K,) given."""
        return self.sample_value[self.leaf_corner if leaves is None else self.leaf_corner[leaves]]

    def leaves_per_level(self) -> list[int]:
        """Leaf count of each level 0..L."""
        return np.bincount(self.leaf_level, minlength=self.max_level + 1).tolist()

    def cells_per_level(self) -> list[int]:
        """Count of all cells (internal and leaves) of each level 0..L."""
        counts = []
        lv = self.leaf_level.astype(np.int64)
        for level in range(self.max_level + 1):
            deeper = lv >= level
            # Ancestors at `level` of leaves at least that deep: their Morton prefix.
            prefixes = self.leaf_start[deeper] >> (3 * (self.max_level - level))
            counts.append(int(len(np.unique(prefixes))))
        return counts

    @property
    def sheet_count(self) -> int:
        """Number of sheet leaves (:mod:`.sheets`)."""
        return int(len(self.sheet_leaf))

    @property
    def rim_count(self) -> int:
        """Number of rim leaves (:mod:`.rims`)."""
        return int(len(self.rim_leaf))

    @cached_property
    def surface_box(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo (3,), hi (3,))`` float64 mesh space: the box of the leaves that can hold the surface (the
        builder's crossing test); the whole cube when none does. Found once per ADF: field operations, the
        live stack and rounding read it at every use."""
        from .crossing import crossing_boxes

        lo, edge = crossing_boxes(self)
        if not len(edge):
            return self.origin.copy(), self.origin + self.size
        return lo.min(axis=0), (lo + edge[:, None]).max(axis=0)

    @cached_property
    def leaf_rim_index(self) -> np.ndarray:
        """(N,) int32 row of every leaf in ``rim_value``: -1 for a leaf without a rim (dense copy)."""
        out = np.full(self.leaf_count, -1, dtype=np.int32)
        out[self.rim_leaf] = np.arange(self.rim_count, dtype=np.int32)
        return out

    @cached_property
    def leaf_sheet_mask(self) -> np.ndarray:
        """(N,) uint8 side mask of every leaf: 0 for a plain leaf (dense copy of the sparse table)."""
        out = np.zeros(self.leaf_count, dtype=np.uint8)
        out[self.sheet_leaf] = self.sheet_mask
        return out

    def stored_arrays(self) -> dict[str, np.ndarray]:
        """The arrays a saved ADF holds (name → array); the sheet table only when there are sheet leaves, the
        level ceiling only when it varies with position."""
        out = {
            "domain": np.concatenate([self.origin, [self.size]]).astype(np.float64),
            "leaf_level": self.leaf_level,
            "sample_value": self.sample_value,
        }
        if self.sheet_count:
            out["sheet_leaf"] = self.sheet_leaf
            out["sheet_mask"] = self.sheet_mask
        if self.rim_count:
            out["rim_leaf"] = self.rim_leaf
            out["rim_value"] = self.rim_value
            out["rim_code"] = self.rim_code
        if self.ceiling is not None:
            out["level_ceiling"] = self.ceiling.levels
        return out

    def bytes_stored(self) -> dict[str, int]:
        """Bytes per stored array, plus ``total``."""
        sizes = {name: int(a.nbytes) for name, a in self.stored_arrays().items()}
        sizes["total"] = sum(sizes.values())
        return sizes
