"""The spatial hash of octree cells: open addressing with linear probing.

A cell ``(level, c)`` hashes to its home slot ``cell_hash(level, c) % M``; a
lookup reads slots ``home, home+1, ...`` (mod ``M``) until it meets the key (a
hit), an empty slot, or ``bound`` slots (both: the key is absent), ``bound``
being the A channel of the home slot (read with the first probe, so free):

* the seed baseline stores the table-wide maximum probe length there, i.e.
  plain linear probing;
* ``per_home_bound`` stores the longest probe sequence of the keys whose home
  is that slot (0 when none is): an absent key usually costs one probe
  instead of a walk to the end of the cluster.

The hash is written with 32-bit unsigned wraparound arithmetic only (multiply,
xor, shift), so numpy ``uint32`` and GLSL ``uint`` give bit-identical results;
``shaders/lib/adf_query.glsl`` has the same function. The Teschner et al.
(2003) spatial-hash primes combine the key, then the MurmurHash3 finaliser
mixes all bits into the low ones the modulo keeps.

Slot texel (RGBA32F, every value an exact float):

* R = ``c.x + 4096 * c.y``   (< 2^24: coordinates are < 2^12 for L <= 12)
* G = ``c.z + 4096 * level``
* B = payload: leaf index (>= 0), or ``-next`` for an interior cell (see :class:`.cells.Cells`)
* A = probe bound of lookups whose home is this slot

An empty slot is ``(-1, -1, -1, 0)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cells import Cells

PRIME_X = np.uint32(73856093)
PRIME_Y = np.uint32(19349663)
PRIME_Z = np.uint32(83492791)
PRIME_LEVEL = np.uint32(2654435761)
#: Coordinates and levels are packed in base 4096 (L <= 12 keeps both < 2^12).
KEY_BASE = 4096
EMPTY = -1.0
#: Fraction of slots used by default: short probe sequences for a 2x memory cost.
DEFAULT_LOAD_FACTOR = 0.5


def fmix32(h: np.ndarray) -> np.ndarray:
    """MurmurHash3 32-bit finaliser on uint32 ``h`` (any shape)."""
    h = np.asarray(h, dtype=np.uint32)
    h = h ^ (h >> np.uint32(16))
    h = h * np.uint32(0x85EBCA6B)
    h = h ^ (h >> np.uint32(13))
    h = h * np.uint32(0xC2B2AE35)
    return h ^ (h >> np.uint32(16))


def cell_hash(level: np.ndarray, coord: np.ndarray) -> np.ndarray:
    """(...,) uint32 hash of cells (``level`` (...,), ``coord`` (..., 3) non-negative ints)."""
    c = np.asarray(coord).astype(np.uint32)
    lv = np.asarray(level).astype(np.uint32)
    h = (c[..., 0] * PRIME_X) ^ (c[..., 1] * PRIME_Y) ^ (c[..., 2] * PRIME_Z) ^ (lv * PRIME_LEVEL)
    return fmix32(h)


def key_pair(level: np.ndarray, coord: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two int64 key words (R, G) of cells, as stored in their slot."""
    c = np.asarray(coord, dtype=np.int64)
    return c[..., 0] + KEY_BASE * c[..., 1], c[..., 2] + KEY_BASE * np.asarray(level, dtype=np.int64)


@dataclass(frozen=True)
class HashTable:
    """A built table.

    Attributes:
        slots: (M, 4) float32 slot texels (see module doc).
        probes: (K,) int64 probes a lookup of each inserted cell needs (displacement + 1).
        max_probes: the largest of ``probes`` (>= 1), the cap of every lookup.
    """

    slots: np.ndarray
    probes: np.ndarray
    max_probes: int

    @property
    def size(self) -> int:
        return int(len(self.slots))

    @property
    def load_factor(self) -> float:
        return len(self.probes) / max(1, self.size)


def table_size(count: int, load_factor: float) -> int:
    """Number of slots M for ``count`` keys at ``load_factor`` (at least one empty slot)."""
    if not 0.0 < load_factor < 1.0:
        raise ValueError(f"load_factor must be in (0, 1), got {load_factor}")
    return max(count + 1, int(np.ceil(count / load_factor)))


def build_table(cells: Cells, load_factor: float = DEFAULT_LOAD_FACTOR,
                priority: np.ndarray | None = None, per_home_bound: bool = False) -> HashTable:
    """Insert ``cells`` into a linear-probing table, vectorised.

    Insertion runs in rounds: every pending key tries its current slot; among
    keys contending for one free slot the first in ``priority`` order (default:
    the order of ``cells``) wins, the others advance one slot. Each key's slot
    is only ever passed over when occupied, so the usual lookup (stop at the key
    or an empty slot) finds it. The result is deterministic.
    """
    count = len(cells)
    size = table_size(count, load_factor)
    home = (cell_hash(cells.level, cells.coord) % np.uint32(size)).astype(np.int64)
    owner = np.full(size, -1, dtype=np.int64)
    disp = np.zeros(count, dtype=np.int64)
    pending = np.arange(count, dtype=np.int64) if priority is None else np.asarray(priority, dtype=np.int64)
    offset = np.zeros(len(pending), dtype=np.int64)
    while len(pending):
        slot = (home[pending] + offset) % size
        free = np.flatnonzero(owner[slot] < 0)
        taken_slots, first = np.unique(slot[free], return_index=True)
        win = free[first]
        owner[taken_slots] = pending[win]
        disp[pending[win]] = offset[win]
        lose = np.ones(len(pending), dtype=bool)
        lose[win] = False
        pending, offset = pending[lose], offset[lose] + 1

    probes = disp + 1
    max_probes = int(probes.max()) if count else 1
    slots = np.full((size, 4), EMPTY, dtype=np.float32)
    if per_home_bound:
        bound = np.zeros(size, dtype=np.int64)
        np.maximum.at(bound, home, probes)
        slots[:, 3] = bound
    else:
        slots[:, 3] = max_probes
    used = owner >= 0
    idx = owner[used]
    ka, kb = key_pair(cells.level[idx], cells.coord[idx])
    slots[used, 0] = ka
    slots[used, 1] = kb
    slots[used, 2] = cells.payload[idx]
    slots[~used, 3] = 0.0  # an empty slot is never a home (a home is always occupied)
    return HashTable(slots, probes, max_probes)
