"""The ``brick`` layout: shared corner samples in small bricks, located without a hash.

Neighbouring leaves share most corners; the other layouts copy all 8 corner
floats into every leaf (32 B per leaf) and find the leaf through a spatial
hash (16 B per slot, ~2.3 slots per leaf). Here the octree is cut at level
``G = L - B`` (``B = min(2, L)``, :func:`brick_levels`):

* ``adf_grid`` ((2^G)^3, texel ``[z, y, x]`` of level-G cell ``(x, y, z)``) holds an
  exact integer per level-G cell, in one of two forms:

  - *16-bit* (R16 unorm, 2 B per cell; whenever bricks + coarse leaves <= 65535 and
    G <= 15: every ADF of level <= 7 the trade-off sweep measured, 37 of its 40 at
    level 8): ``v = texel * 65535``. The
    coarse leaves come first, ordered by level (then leaf order), so ``v`` below
    ``end(G)`` is coarse leaf ``v``, whose level is the first ``l`` with
    ``v < end(l)``; ``end(l)``, the number of coarse leaves of level <= l, is 16-bit
    slot ``l`` of the uniforms ``adf_coarse_ends_lo``/``_hi`` (two slots per int).
    ``v >= end(G)`` is brick ``v - end(G)``. Bit 15 of ``adf_brick_shifts`` says so.
  - *32-bit* (R32F, 4 B per cell; larger ADFs, and packs stored before the 16-bit
    form): ``b >= 0`` names the brick of a cell whose leaves are deeper than G;
    ``-1 - (16 i + l)`` a *coarse* leaf ``i`` (leaf order) of level ``l <= G`` covering it.

  The grid is a quarter to a third of the layout's bytes at level 8: halving it is
  what brings the preview's memory to half OpenVDB's on every shared mesh.
* A **brick** is one such cell. Its samples live in *cubes* of 3^3 lattice
  points (``CUBE``): cube ``first`` holds the cell's level-(G+1) lattice (the
  corners of its level-(G+1) children), then one cube per *interior* child, in
  octant order, holds that child's finest lattice (the corners of its level-L
  leaves). Every corner of every leaf in the cell is one cube point, so a leaf
  needs neither corner copies nor an index: its corners are found by position,
  2 x 2 x 2 adjacent atlas texels. A cube point that is no leaf's corner holds
  the brick's minimum and is never read.
  Values are quantised to 16 bits relative to the brick's range,
  ``d = lo + range * q / 65535`` (``values='u16'``, R16 unorm texels: 2 B per
  point), or kept as float32 (``values='float32'``, R32F, ``lo = 0, range = 1``).
  Cubes lie in a 3D atlas ``adf_bricks``; cube ``s`` is block
  ``(s & (NX-1), (s >> sx) & (2^sy - 1), (s >> sx) >> sy)`` of 3^3 texels
  (:func:`cube_atlas_blocks`: NX a power of two, shifts only in the shader).
* ``adf_brick_info`` (RGBA32F, one texel per brick, rows of ``2^shift``; the uniform ``adf_brick_shifts``
  packs this shift, ``sx`` and ``sy`` below, 5 bits each):
  ``(lo, range, mask, first)``: the quantisation, ``mask`` bit ``k`` set when
  child ``k = dx + 2 dy + 4 dz`` of the level-G cell is a leaf (level G + 1;
  otherwise its leaves have level G + 2 = L, the tree below G being at most
  B = 2 deep), and the brick's first cube (the cube of interior child ``k`` is
  ``first + 1 + popcount(~mask & (2^k - 1))``).
* Coarse leaves (level <= G) keep their 8 corners in ``adf_leaves`` (2 texels
  each, in leaf order, as in the other layouts), quantised to 16 bits relative to
  the leaf's own corner range (RGBA16 unorm) with ``(lo, range)`` in ``adf_coarse_info``
  (RG32F, one texel per coarse leaf, rows of half ``adf_leaves``' width); float32 corners and ``(0, 1)``
  for ``values='float32'``.

Quantisation error of a corner: at most ``range / 131070`` (half a step) plus
float32 rounding, ``range`` being the spread of the brick's samples — at most
``2^B * sqrt(3)`` finest cells where the field is 1-Lipschitz. That is 5e-5 of a
finest cell at B = 2, far below the tracer's hit tolerance (0.05 finest cell)
and any build threshold (:func:`quantisation_bound` gives the exact figure per point).

Normals (``oct16``): every cube point gets its smooth sample normal
in an R16 atlas ``adf_brick_normals`` parallel to ``adf_bricks``, octahedral
2 x 8 bits (``code = ox + 256 oy``, :func:`encode_oct16`); coarse leaves keep 8 such
codes (exact floats) in 2 RGBA texels of ``adf_normals``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import lattice
from ..core.adf import ADF
from .texture_layout import MAX_2D_SIDE, MAX_3D_SIDE, MAX_EXACT_INT, TextureLimitError, wrap_rows

#: Levels resolved inside a brick (the brick of a level-G cell is its (2^B + 1)^3 finest lattice points).
BRICK_DEPTH = 2
#: Edge of a sample cube (texels): the 3^3 lattice of one cell's 8 children.
CUBE = 3
#: Cubes per atlas row (a power of two, 3 * 512 <= 2048 texels).
MAX_CUBES_PER_ROW = 512
#: Quantisation levels of ``values='u16'``.
Q_MAX = 65535
VALUE_FORMATS = ("u16", "float32")
#: Largest header row width (a power of two: the shader splits a brick id with a shift and a mask).
MAX_INFO_WIDTH = 4096
#: Octahedral steps per axis of oct16 (codes 0..254 of 8 bits: an odd count keeps 0 and +-1 exact).
OCT_STEPS = 254
#: Coarse-leaf grid entries pack the level in 4 bits (32-bit grid).
LEVEL_BASE = 16
#: Largest grid value of the 16-bit index grid, and the deepest G it serves (16 slots of 16 bits
#: in the two ivec4 uniforms ``adf_coarse_ends_lo``/``_hi``).
GRID16_MAX = 65535
GRID16_MAX_LEVEL = 15
#: Bit of ``adf_brick_shifts`` set when the index grid is 16-bit (below it: three 5-bit shifts).
GRID16_BIT = 1 << 15


def grid_is_16bit(grid_level: int, bricks: int, coarse: int) -> bool:
    """Whether the index grid of ``bricks`` bricks and ``coarse`` coarse leaves takes the 16-bit form."""
    return grid_level <= GRID16_MAX_LEVEL and bricks + coarse <= GRID16_MAX + 1


def coarse_end_uniforms(ends) -> dict:
    """The 16-bit grid's coarse ends as uniforms: ``adf_coarse_ends_lo``/``_hi`` hold ``ends[l]``
    (<= 65535, l <= 15) in 16-bit slots, two per int32 (slot ``l`` is bits ``16 (l & 1)`` of component
    ``(l >> 1) & 3`` of ``_lo`` for l < 8, else of ``_hi``), the slots past the last end 65535, so that a
    coarse id's level is the number of slots <= it (the shader's ``adf_coarse_level``);
    ``adf_coarse_count`` is the last end (ids from it on are bricks)."""
    ends = [int(e) for e in ends]
    slots = ends + [GRID16_MAX] * (2 * 8 - len(ends)) if ends else [0] * 16
    words = np.zeros(8, dtype=np.int64)
    for level, end in enumerate(slots):
        words[level >> 1] |= end << (16 * (level & 1))
    words = np.where(words >= 1 << 31, words - (1 << 32), words)  # as the shader's signed int reads them
    return {"adf_coarse_count": ends[-1] if ends else 0,
            "adf_coarse_ends_lo": [int(w) for w in words[:4]], "adf_coarse_ends_hi": [int(w) for w in words[4:]]}


def coarse_ends(uniforms) -> np.ndarray:
    """(16,) int64 ``end(l)`` slots of :func:`coarse_end_uniforms` (what the shader's ``adf_coarse_level`` reads)."""
    words = np.array(list(uniforms["adf_coarse_ends_lo"]) + list(uniforms["adf_coarse_ends_hi"]), dtype=np.int64)
    words &= 0xFFFFFFFF
    return np.stack([words & 0xFFFF, words >> 16], axis=1).reshape(-1)


def brick_levels(max_level: int) -> tuple[int, int]:
    """``(G, B)``: level of the index grid and depth of a brick for an ADF of depth ``max_level``."""
    b = min(BRICK_DEPTH, int(max_level))
    return int(max_level) - b, b


@dataclass(frozen=True)
class BrickTextures:
    """The brick layout's arrays (see module doc); ``count`` bricks, ``coarse`` coarse leaves."""

    grid: np.ndarray          # (n, n, n, 1) uint16 (16-bit form) or float32 (32-bit form)
    atlas: np.ndarray         # (NZ*3, NY*3, NX*3, 1) uint16 or float32: the sample cubes
    info: np.ndarray          # (H, W, 4) float32 brick headers
    leaves: np.ndarray        # (H, W, 4) uint16 (or float32) coarse-leaf corners
    coarse_info: np.ndarray   # (H, W, 2) float32 (lo, range) of every coarse leaf
    count: int                # bricks
    cubes: int
    coarse: int
    coarse_leaf: np.ndarray   # (C,) int64 leaf index of every coarse leaf
    cube_origin: np.ndarray   # (cubes, 3) int64 finest-lattice point of every cube's first texel
    cube_step: np.ndarray     # (cubes,) int64 its lattice step (finest cells)
    blocks: tuple             # (NX, NY, NZ) cubes per atlas axis
    cube_shifts: tuple        # (log2 NX, row shift): cube s is block (s & NX-1, s >> sx & (2^sy - 1), s >> sx >> sy)
    grid_level: int
    depth: int
    info_shift: int
    values: str
    coarse_ends: np.ndarray   # (G + 1,) int64 coarse leaves of level <= l (16-bit grid), else empty

    @property
    def grid16(self) -> bool:
        return self.grid.dtype == np.uint16

    def uniforms(self) -> dict:
        """The query's brick uniforms: ``adf_brick_level``, ``adf_brick_shifts`` and the coarse ends."""
        shifts = self.info_shift | self.cube_shifts[0] << 5 | self.cube_shifts[1] << 10
        return {"adf_brick_level": self.grid_level, "adf_brick_shifts": shifts | (GRID16_BIT if self.grid16 else 0),
                **coarse_end_uniforms(self.coarse_ends)}


def cube_atlas_blocks(cubes: int) -> tuple[int, int, int, int, int]:
    """``(NX, NY, NZ, sx, sy)``: cubes per atlas axis and the shifts the shader splits a cube id with.

    NX is a power of two (<= 512), so ``x = s & (NX - 1)``; one z-slab of NY rows when the cubes
    fit (``sy`` = 30: no row wraps), else NY = 512 rows per slab (``sy`` = 9).
    """
    per_side = MAX_3D_SIDE // CUBE
    nx = 1
    while nx < min(max(cubes, 1), MAX_CUBES_PER_ROW):
        nx *= 2
    rows = max(1, -(-cubes // nx))
    if rows <= per_side:
        return nx, rows, 1, nx.bit_length() - 1, 30
    ny = MAX_CUBES_PER_ROW
    nz = -(-rows // ny)
    if nz > per_side:
        raise TextureLimitError(f"{cubes} sample cubes do not fit a {MAX_3D_SIDE}^3 atlas; use a lower max_level")
    return nx, ny, nz, nx.bit_length() - 1, ny.bit_length() - 1


def level_g_cells(adf: ADF, grid_level: int) -> tuple[np.ndarray, np.ndarray]:
    """(n^3,) leaf index covering each level-G cell (row-major [z, y, x]) and (n^3,) its level."""
    n = 1 << grid_level
    z, y, x = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    coord = np.stack([x, y, z], axis=-1).reshape(-1, 3).astype(np.int64)
    start = lattice.morton_encode(coord << (adf.max_level - grid_level))
    leaf = np.searchsorted(adf.leaf_start, start, side="right") - 1
    return leaf, adf.leaf_level[leaf].astype(np.int64)


def brick_textures(adf: ADF, values: str = "u16", grid_bits: int | None = None) -> BrickTextures:
    """Build the brick layout's textures of ``adf`` (``values``: ``u16`` or ``float32``; ``grid_bits``:
    the index grid's form, 16 or 32; None: 16 where it fits, :func:`grid_is_16bit`)."""
    if values not in VALUE_FORMATS:
        raise ValueError(f"values must be one of {', '.join(VALUE_FORMATS)}, got {values!r}")
    if grid_bits not in (None, 16, 32):
        raise ValueError(f"grid_bits must be 16, 32 or None, got {grid_bits!r}")
    L = adf.max_level
    G, B = brick_levels(L)
    if (1 << G) > MAX_3D_SIDE:
        raise TextureLimitError(f"max_level {L}: the level-{G} index grid exceeds {MAX_3D_SIDE}^3")
    n, P, span = 1 << G, (1 << B) + 1, 1 << B
    cell_leaf, cell_level = level_g_cells(adf, G)

    # Coarse leaves (level <= G), in leaf order; by level first for the 16-bit grid.
    levels = adf.leaf_level.astype(np.int64)
    coarse_leaf = np.flatnonzero(levels <= G)
    # Bricks: the level-G cells whose leaves are deeper, numbered in Morton (leaf) order.
    deep_cells = np.flatnonzero(cell_level > G)
    order = np.argsort(cell_leaf[deep_cells], kind="stable")
    deep_cells = deep_cells[order]
    count = len(deep_cells)
    shallow = cell_level <= G
    fits16 = grid_is_16bit(G, count, len(coarse_leaf))
    if grid_bits == 16 and not fits16:
        raise TextureLimitError(f"{count} bricks and {len(coarse_leaf)} coarse leaves do not fit a 16-bit index grid")
    if fits16 and grid_bits != 32:
        coarse_leaf = coarse_leaf[np.argsort(levels[coarse_leaf], kind="stable")]
        ends = np.cumsum(np.bincount(levels[coarse_leaf], minlength=G + 1))[: G + 1].astype(np.int64)
        first_brick = len(coarse_leaf)
    else:
        if len(coarse_leaf) * LEVEL_BASE + LEVEL_BASE >= MAX_EXACT_INT:
            raise TextureLimitError(f"{len(coarse_leaf)} coarse leaves: grid entries would not be exact in float32")
        if count >= MAX_EXACT_INT:
            raise TextureLimitError(f"{count} bricks: brick ids would not be exact in float32")
        ends, first_brick = np.zeros(0, np.int64), 0
    coarse_of_leaf = np.full(adf.leaf_count, -1, dtype=np.int64)
    coarse_of_leaf[coarse_leaf] = np.arange(len(coarse_leaf))
    grid = np.empty(n ** 3, dtype=np.float64)
    if len(ends):
        grid[shallow] = coarse_of_leaf[cell_leaf[shallow]]
    else:
        grid[shallow] = -1.0 - (coarse_of_leaf[cell_leaf[shallow]] * LEVEL_BASE + cell_level[shallow])
    grid[deep_cells] = first_brick + np.arange(count)
    brick_cell = np.stack([deep_cells % n, (deep_cells // n) % n, deep_cells // (n * n)], axis=1).astype(np.int64)

    # Every deep leaf's corners, scattered into its brick's lattice (each lattice point is one sample).
    deep_leaf = np.flatnonzero(adf.leaf_level.astype(np.int64) > G)
    brick_of_cell = np.full(n ** 3, -1, dtype=np.int64)
    brick_of_cell[deep_cells] = np.arange(count)
    anc = adf.leaf_coord[deep_leaf] >> (adf.leaf_level[deep_leaf].astype(np.int64) - G)[:, None]
    leaf_brick = brick_of_cell[anc[:, 0] + n * anc[:, 1] + n * n * anc[:, 2]]
    corners = lattice.corner_lattice(adf.leaf_level[deep_leaf], adf.leaf_coord[deep_leaf], L)  # (K, 8, 3)
    local = corners - (anc * span)[:, None, :]
    flat = ((leaf_brick[:, None] * P + local[..., 2]) * P + local[..., 1]) * P + local[..., 0]
    lattice_value = np.full(count * P ** 3, np.nan, dtype=np.float64)
    lattice_value[flat.ravel()] = adf.sample_value[adf.leaf_corner[deep_leaf]].ravel()
    lattice_value = lattice_value.reshape(count, P ** 3)
    with np.errstate(all="ignore"):
        lo = np.nanmin(lattice_value, axis=1) if count else np.zeros(0)
        hi = np.nanmax(lattice_value, axis=1) if count else np.zeros(0)
    lattice_value = np.where(np.isnan(lattice_value), lo[:, None], lattice_value)

    # Mask: which level-(G+1) children of each brick cell are leaves (all of them when B = 1).
    mask = np.zeros(count, dtype=np.int64)
    child = deep_leaf[adf.leaf_level[deep_leaf].astype(np.int64) == G + 1]
    if len(child):
        c = adf.leaf_coord[child]
        cell = c >> 1
        octant = (c[:, 0] & 1) + 2 * (c[:, 1] & 1) + 4 * (c[:, 2] & 1)
        cb = brick_of_cell[cell[:, 0] + n * cell[:, 1] + n * n * cell[:, 2]]
        np.bitwise_or.at(mask, cb, np.left_shift(1, octant))

    # Cubes: per brick its level-(G+1) lattice (the corners of its leaf children), then the finest
    # lattice of each interior child, in octant order. Each cube is 3^3 points.
    lat = lattice_value.reshape(count, P, P, P)  # [b, z, y, x]
    half = span // 2 if B else 0
    interior = ((mask[:, None] >> np.arange(8)[None]) & 1) == 0 if B == 2 else np.zeros((count, 8), bool)
    per_brick = 1 + interior.sum(axis=1)
    first = np.concatenate([[0], np.cumsum(per_brick)[:-1]]).astype(np.int64) if count else np.zeros(0, np.int64)
    cubes = int(per_brick.sum()) if count else 0
    if cubes >= MAX_EXACT_INT:
        raise TextureLimitError(f"{cubes} sample cubes: cube ids would not be exact in float32")
    cube_value = np.empty((cubes, CUBE, CUBE, CUBE))
    cube_origin = np.empty((cubes, 3), dtype=np.int64)
    cube_step = np.empty(cubes, dtype=np.int64)
    if count:
        step = max(half, 1)
        cube_value[first] = lat[:, ::step, ::step, ::step][:, :CUBE, :CUBE, :CUBE]
        cube_origin[first] = brick_cell * span
        cube_step[first] = step
        bi, k = np.nonzero(interior)
        if len(bi):
            rank = np.cumsum(interior, axis=1)[bi, k]  # 1-based among the brick's interior children
            cid = first[bi] + rank
            o = np.stack([k & 1, (k >> 1) & 1, k >> 2], axis=1)
            zz, yy, xx = (2 * o[:, 2])[:, None] + np.arange(CUBE), (2 * o[:, 1])[:, None] + np.arange(CUBE), \
                (2 * o[:, 0])[:, None] + np.arange(CUBE)
            cube_value[cid] = lat[bi[:, None, None, None], zz[:, :, None, None], yy[:, None, :, None],
                                  xx[:, None, None, :]]
            cube_origin[cid] = brick_cell[bi] * span + 2 * o
            cube_step[cid] = 1
    cube_brick = np.repeat(np.arange(count), per_brick) if count else np.zeros(0, np.int64)

    if values == "u16":
        stored, info_lo, info_range = quantise(cube_value, lo[cube_brick], hi[cube_brick])
        if count:
            info_lo, info_range = info_lo[first], info_range[first]  # per brick (every cube of a brick alike)
        else:
            info_lo, info_range = np.zeros(0, np.float32), np.zeros(0, np.float32)
    else:
        stored = cube_value.astype(np.float32)
        info_lo, info_range = np.zeros(count, np.float32), np.ones(count, np.float32)

    nx, ny, nz, shift_x, shift_y = cube_atlas_blocks(cubes)
    atlas = np.zeros((nz * CUBE, ny * CUBE, nx * CUBE), dtype=stored.dtype)
    if cubes:
        cid = np.arange(cubes)
        cx, cy, cz = cid & (nx - 1), (cid >> shift_x) & ((1 << shift_y) - 1), (cid >> shift_x) >> shift_y
        view = atlas.reshape(nz, CUBE, ny, CUBE, nx, CUBE)
        view[cz, :, cy, :, cx, :] = stored
    info_rows = np.stack([info_lo.astype(np.float64), info_range.astype(np.float64), mask, first],
                         axis=1) if count else np.zeros((0, 4))
    width = 8
    while width * 2 <= min(max(count, 8), MAX_INFO_WIDTH):
        width *= 2
    if -(-max(count, 1) // width) > MAX_2D_SIDE:
        raise TextureLimitError(f"{count} brick headers do not fit a {MAX_2D_SIDE}-row texture")
    info = wrap_rows(info_rows.astype(np.float32) if count else np.zeros((1, 4), np.float32), width,
                     name="adf_brick_info")
    leaves, coarse_info = coarse_textures(adf.leaf_corner_values()[coarse_leaf], values)
    grid = grid.astype(np.uint16 if len(ends) else np.float32).reshape(n, n, n, 1)
    return BrickTextures(
        grid=grid, atlas=atlas[..., None], info=info, leaves=leaves,
        coarse_info=coarse_info,
        count=count, cubes=cubes, coarse=len(coarse_leaf), coarse_leaf=coarse_leaf, cube_origin=cube_origin,
        cube_step=cube_step, blocks=(nx, ny, nz), cube_shifts=(shift_x, shift_y), grid_level=G, depth=B,
        info_shift=int(width).bit_length() - 1, values=values, coarse_ends=ends,
    )


def quantise(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """16-bit codes of float64 ``values`` (K, ...) relative to per-row [lo, hi]: (q uint16, lo32, range32)
    with ``lo32 + range32 * q / 65535`` within half a step of each value."""
    lo32 = lo.astype(np.float32)
    rng32 = (hi - lo32.astype(np.float64)).astype(np.float32)
    # The range must cover hi after rounding lo to float32: widen by one ulp where needed.
    short = lo32.astype(np.float64) + rng32.astype(np.float64) < hi
    rng32[short] = np.nextafter(rng32[short], np.float32(np.inf))
    scale = np.where(rng32 > 0, rng32.astype(np.float64), 1.0)
    shape = (-1,) + (1,) * (values.ndim - 1)
    q = np.rint((values - lo32.astype(np.float64).reshape(shape)) / scale.reshape(shape) * Q_MAX)
    return np.clip(q, 0, Q_MAX).astype(np.uint16), lo32, rng32


def coarse_textures(corners: np.ndarray, values: str) -> tuple[np.ndarray, np.ndarray]:
    """``adf_leaves`` and ``adf_coarse_info`` of the coarse leaves' (C, 8) corners: 16-bit codes relative
    to each leaf's own corner range (2 RGBA16 texels) and its (lo, range) (one RG32F texel); float32
    corners with (0, 1) for ``values='float32'``."""
    c = np.asarray(corners, dtype=np.float64).reshape(-1, 8)
    if not len(c):
        dtype = np.uint16 if values == "u16" else np.float32
        return wrap_rows(np.zeros((1, 4)), name="adf_leaves").astype(dtype), np.zeros((1, 4, 2), np.float32)
    if values == "u16":
        q, lo, rng = quantise(c, c.min(axis=1), c.max(axis=1))
        leaves = wrap_rows(q.reshape(-1, 4).astype(np.float32), name="adf_leaves").astype(np.uint16)
        info = np.stack([lo, rng], axis=1)
    else:
        leaves = wrap_rows(c.astype(np.float32).reshape(-1, 4), name="adf_leaves")
        info = np.tile(np.array([[0.0, 1.0]], np.float32), (len(c), 1))
    # One texel per coarse leaf in rows of half ``adf_leaves``' width (2 texels per leaf there): the shader
    # addresses both with ``adf_leaves_width``, no uniform of its own.
    h, w = leaves.shape[:2]
    rows = np.zeros((h * (w // 2), 2), dtype=np.float32)
    rows[: len(info)] = info
    return leaves, rows.reshape(h, w // 2, 2)


def lattice_points(bt: BrickTextures) -> np.ndarray:
    """(cubes, 27, 3) int64 finest-lattice point of every cube texel, [cube, (z, y, x) flattened]."""
    z, y, x = np.meshgrid(np.arange(CUBE), np.arange(CUBE), np.arange(CUBE), indexing="ij")
    local = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    return bt.cube_origin[:, None, :] + local[None] * bt.cube_step[:, None, None]


def brick_normal_atlas(bt: BrickTextures, sample_normal_at) -> np.ndarray:
    """(atlas shape) uint16 oct16 normals of every cube lattice point; ``sample_normal_at(points)``
    -> (K, 3) normals at (K, 3) lattice points (never-read points may get any normal)."""
    out = np.zeros(bt.atlas.shape[:3], dtype=np.uint16)
    if not bt.cubes:
        return out[..., None]
    codes = encode_oct16(sample_normal_at(lattice_points(bt).reshape(-1, 3))).reshape(bt.cubes, CUBE, CUBE, CUBE)
    nx, ny, nz = bt.blocks
    sx, sy = bt.cube_shifts
    cid = np.arange(bt.cubes)
    view = out.reshape(nz, CUBE, ny, CUBE, nx, CUBE)
    view[(cid >> sx) >> sy, :, (cid >> sx) & ((1 << sy) - 1), :, cid & (nx - 1), :] = codes
    return out[..., None]


def encode_oct16(n: np.ndarray) -> np.ndarray:
    """(...,) uint16 octahedral codes ``ox + 256 oy`` (8 bits each, 0..254) of (..., 3) vectors (zero -> +z)."""
    n = np.asarray(n, dtype=np.float64)
    s = np.abs(n).sum(axis=-1, keepdims=True)
    e = np.divide(n, s, out=np.zeros_like(n), where=s > 0)
    e[..., 2] = np.where(s[..., 0] > 0, e[..., 2], 1.0)
    x, y = e[..., 0].copy(), e[..., 1].copy()
    low = e[..., 2] < 0
    sx = np.where(x >= 0, 1.0, -1.0)
    sy = np.where(y >= 0, 1.0, -1.0)
    x[low], y[low] = ((1 - np.abs(e[..., 1])) * sx)[low], ((1 - np.abs(e[..., 0])) * sy)[low]
    q = np.clip(np.rint((np.stack([x, y], -1) * 0.5 + 0.5) * OCT_STEPS), 0, OCT_STEPS).astype(np.int64)
    return (q[..., 0] + 256 * q[..., 1]).astype(np.uint16)


def decode_oct16(code: np.ndarray) -> np.ndarray:
    """(..., 3) float64 unit vectors of oct16 codes (the shader's ``adf_decode_oct16``)."""
    c = np.asarray(code).astype(np.int64)
    x = (c & 255) / OCT_STEPS * 2 - 1
    y = (c >> 8) / OCT_STEPS * 2 - 1
    z = 1 - np.abs(x) - np.abs(y)
    t = np.clip(-z, 0, None)
    x = x + np.where(x >= 0, -t, t)
    y = y + np.where(y >= 0, -t, t)
    v = np.stack([x, y, z], -1)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _wrapped_bytes(n: int, channels: int, width: int, itemsize: int = 4) -> int:
    """Bytes of :func:`.texture_layout.wrap_rows` of ``n`` items (at least one texel)."""
    n = max(n, 1)
    w = min(width, max(8, -(-n // 8) * 8), MAX_2D_SIDE)
    if -(-n // w) > MAX_2D_SIDE:
        w = MAX_2D_SIDE
    return -(-n // w) * w * channels * itemsize


def layout_bytes(max_level: int, cells_per_level, leaves_per_level, values: str = "u16",
                 normals: bool = False) -> int:
    """GPU bytes of the brick layout from the octree's counts alone (equal to ``pack(...).bytes['total']``).

    Lets reports price ADFs that were measured before this layout existed (their rows keep the counts).
    """
    G, B = brick_levels(max_level)
    count = int(cells_per_level[G]) - int(leaves_per_level[G])
    coarse = int(sum(leaves_per_level[: G + 1]))
    # One cube per brick, plus one per interior level-(G+1) cell when B = 2 (level-L leaves below it).
    cubes = count + (int(cells_per_level[G + 1]) - int(leaves_per_level[G + 1]) if B == 2 else 0)
    item = 2 if values == "u16" else 4
    nx, ny, nz, _, _ = cube_atlas_blocks(cubes)
    atlas_texels = nx * ny * nz * CUBE ** 3
    width = 8
    while width * 2 <= min(max(count, 8), MAX_INFO_WIDTH):
        width *= 2
    grid_item = 2 if grid_is_16bit(G, count, coarse) else 4
    total = (8 ** G) * grid_item + atlas_texels * item + _wrapped_bytes(count, 4, width) + 16  # grid, atlas, info, hash
    total += _wrapped_bytes(2 * coarse, 4, 4096, item) + _wrapped_bytes(2 * coarse, 1, 4096)  # leaves + ranges
    if normals:
        total += _wrapped_bytes(2 * coarse, 4, 4096) + atlas_texels * 2
    else:
        total += 16 + 4  # the dummy normal textures
    # The sheet leaves' mask texture: 1 texel without sheet leaves (counts cannot tell how many
    # rows an ADF with sheet leaves adds: gpu/sheet_masks.py, 16 KiB per 4096 leaf handles).
    return total + 4
