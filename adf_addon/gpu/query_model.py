"""Vectorised numpy emulation of the GLSL QUERY in ``shaders/lib/adf_query.glsl``.

Reads only a :class:`~.pack.GPUPack`'s textures and uniforms, with the same
hash, probing, level resume and float32 cell arithmetic as the shader, and
counts the probes (texel fetches of ``adf_hash`` and ``adf_grid``) of every
query. It is the executable specification of the shader and the instrument
that measures probes per query.

QUERY(level, u): start at the resume level clamped to 0..L; look up the cell of
that level containing ``u``: a leaf ends the query, an interior cell sends it
down to the level its payload names (the next level, or with jump hints the
shallowest leaf level below it), an absent cell one level up. With a grid (``adf_grid_level``
G >= 0) a level <= G reads the grid instead: a leaf of level <= G ends the
query, otherwise it continues in the hash at level G+1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.sampling import rim_shell_gradient, rim_shell_value, side_signs
from .bricks import GRID16_BIT, coarse_ends
from .hash_table import cell_hash, key_pair
from .sheet_masks import RIM_CODE
from .texture_layout import fetch

#: Lookup result of an absent cell; a leaf gives its index (>= 0), an interior cell ``-next`` (-1..-L).
ABSENT = -64


@dataclass(frozen=True)
class QueryResult:
    """Per query: ``leaf`` (N,) int64 leaf index, ``level`` (N,) int64 where it stopped
    (the next resume level), ``probes`` (N,) int64 texel fetches of hash and grid."""

    leaf: np.ndarray
    level: np.ndarray
    probes: np.ndarray


def fine_cell(u: np.ndarray, max_level: int) -> np.ndarray:
    """(N, 3) int64 finest-level cell of (N, 3) normalised points, as the shader computes it.

    float32 like the GPU: ``u`` is rounded to float32, clamped to [0, 1],
    scaled by 2^L (exact), floored and clamped to 2^L - 1, so a point on the
    far box face u = 1 lands in the last cell exactly as ``core.sampling.locate``.
    """
    n = 1 << max_level
    uc = np.clip(np.asarray(u, dtype=np.float32).reshape(-1, 3), np.float32(0), np.float32(1))
    return np.minimum(np.floor(uc * np.float32(n)).astype(np.int64), n - 1)


def hash_lookup(pack, level: np.ndarray, coord: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Look cells up in ``adf_hash``: (payload (K,) int64 — leaf index, -next or ABSENT; probes (K,))."""
    table = pack.textures["adf_hash"]
    size = int(pack.uniforms["adf_hash_size"])
    ka, kb = key_pair(level, coord)
    slot = (cell_hash(level, coord) % np.uint32(size)).astype(np.int64)
    result = np.full(len(slot), ABSENT, dtype=np.int64)
    probes = np.zeros(len(slot), dtype=np.int64)
    bound = np.ones(len(slot), dtype=np.int64)
    active = np.arange(len(slot))
    for k in range(int(pack.uniforms["adf_hash_max_probes"])):
        if not len(active):
            break
        entry = fetch(table, slot[active])
        probes[active] += 1
        if k == 0:  # the home slot carries the probe bound of its keys
            bound[:] = np.minimum(entry[:, 3].astype(np.int64), int(pack.uniforms["adf_hash_max_probes"]))
        a = entry[:, 0].astype(np.int64)
        hit = (a == ka[active]) & (entry[:, 1].astype(np.int64) == kb[active])
        result[active[hit]] = entry[hit, 2].astype(np.int64)
        # An empty slot, or the home's bound reached, ends the probe sequence: absent.
        going = ~hit & (a >= 0) & (k + 1 < bound[active])
        active = active[going]
        slot[active] = (slot[active] + 1) % size
    return result, probes


def query(pack, u: np.ndarray, level) -> QueryResult:
    """QUERY of (N, 3) normalised points ``u`` from resume ``level`` (int or (N,) ints).

    The ``brick`` layout (``adf_brick_level`` >= 0) needs no walk and ignores ``level``.
    """
    if int(pack.uniforms.get("adf_brick_level", -1)) >= 0:
        return brick_query(pack, u)
    max_level = int(pack.uniforms["adf_max_level"])
    grid_level = int(pack.uniforms["adf_grid_level"])
    fine = fine_cell(u, max_level)
    count = len(fine)
    lv = np.clip(np.broadcast_to(np.asarray(level, dtype=np.int64), (count,)), 0, max_level).copy()
    leaf = np.full(count, -1, dtype=np.int64)
    probes = np.zeros(count, dtype=np.int64)
    active = np.arange(count)
    for _ in range(max_level + 3):  # the shader's loop bound: a walk visits at most L + 2 levels
        if not len(active):
            break
        in_grid = lv[active] <= grid_level
        g = active[in_grid]
        if len(g):
            gc = fine[g] >> (max_level - grid_level)
            texel = pack.textures["adf_grid"][gc[:, 2], gc[:, 1], gc[:, 0]]
            probes[g] += 1
            found = texel[:, 0] >= 0
            leaf[g[found]] = texel[found, 0].astype(np.int64)
            lv[g[found]] = texel[found, 1].astype(np.int64)
            lv[g[~found]] = grid_level + 1
        h = active[~in_grid]
        done_h = np.zeros(len(h), dtype=bool)
        if len(h):
            res, p = hash_lookup(pack, lv[h], fine[h] >> (max_level - lv[h])[:, None])
            probes[h] += p
            done_h = res >= 0
            leaf[h[done_h]] = res[done_h]
            miss = h[~done_h]
            lv[miss] = np.where(res[~done_h] == ABSENT, lv[miss] - 1, -res[~done_h])
        done = np.zeros(count, dtype=bool)
        done[leaf >= 0] = True
        active = active[~done[active]]
    return QueryResult(leaf, lv, probes)


def local_coords(u: np.ndarray, result: QueryResult, max_level: int) -> np.ndarray:
    """(N, 3) float64 coordinates in [0, 1] inside the found leaf (the shader's ``t``)."""
    uc = np.clip(np.asarray(u, dtype=np.float32).reshape(-1, 3), 0, 1).astype(np.float64)
    scale = np.left_shift(1, result.level).astype(np.float64)[:, None]
    cell = fine_cell(u, max_level) >> (max_level - result.level)[:, None]
    return np.clip(uc * scale - cell, 0.0, 1.0)


def corner_values(pack, leaf: np.ndarray) -> np.ndarray:
    """(N, 8) float32 corner distances of leaf handles: ``adf_leaves`` (2 texels per leaf) for
    handles >= 0, the brick atlas for the ``brick`` layout's negative handles (as ``adf_corners``)."""
    tex = pack.textures["adf_leaves"]
    leaf = np.asarray(leaf, dtype=np.int64)
    out = np.empty((len(leaf), 8), dtype=np.float32)
    own = leaf >= 0
    corners = np.concatenate([fetch(tex, 2 * leaf[own]), fetch(tex, 2 * leaf[own] + 1)], axis=1)
    if int(pack.uniforms.get("adf_brick_level", -1)) >= 0:
        # A brick layout's coarse leaves: corners relative to their own (lo, range).
        r = fetch(pack.textures["adf_coarse_info"], leaf[own])  # rows of half adf_leaves' width
        corners = (r[:, :1] + r[:, 1:2] * _unorm(corners)).astype(np.float32)
    out[own] = corners
    if not own.all():
        out[~own] = brick_corner_values(pack, leaf[~own])
    return out


# ------------------------------------------------------------------ bricks
#: Handle of a brick leaf: ``-1 - ((b * 8 + k) * 8 + c)``: brick ``b``, the level-(G+1) child ``k`` of
#: its cell holding the point, and for a level-L leaf its corner ``c = cx + 2 cy + 4 cz`` in the child's
#: cube (see ``adf_brick_query`` in the GLSL).


def _popcount8(v: np.ndarray) -> np.ndarray:
    v = v - ((v >> 1) & 0x55)
    v = (v & 0x33) + ((v >> 2) & 0x33)
    return (v + (v >> 4)) & 0x0F


def brick_query(pack, u: np.ndarray) -> QueryResult:
    """The ``brick`` layout's QUERY: one grid fetch, one header fetch for cells deeper than G."""
    max_level = int(pack.uniforms["adf_max_level"])
    g = int(pack.uniforms["adf_brick_level"])
    depth = max_level - g
    fine = fine_cell(u, max_level)
    gc = fine >> depth
    e = pack.textures["adf_grid"][gc[:, 2], gc[:, 1], gc[:, 0], 0].astype(np.int64)
    probes = np.ones(len(fine), dtype=np.int64)
    leaf = np.empty(len(fine), dtype=np.int64)
    level = np.empty(len(fine), dtype=np.int64)
    if int(pack.uniforms["adf_brick_shifts"]) & GRID16_BIT:
        # 16-bit grid: coarse leaves first (by level), then the bricks (the uint16 texel is v itself).
        ends = coarse_ends(pack.uniforms)
        coarse = e < ends[g]
        level[coarse] = np.searchsorted(ends[: g + 1], e[coarse], side="right")
        leaf[coarse] = e[coarse]
        e = e - ends[g]
    else:
        coarse = e < 0
        code = -1 - e[coarse]
        level[coarse] = code & 15
        leaf[coarse] = code >> 4
    deep = np.flatnonzero(~coarse)
    if len(deep):
        b = e[deep]
        info = _brick_info(pack, b)
        probes[deep] += 1
        mask = info[:, 2].astype(np.int64)
        sub = fine[deep] - (gc[deep] << depth)
        o = sub >> max(depth - 1, 0)
        k = o[:, 0] + 2 * o[:, 1] + 4 * o[:, 2]
        leaf_child = ((mask >> k) & 1) == 1
        c = np.where(leaf_child[:, None], 0, sub - 2 * o)
        level[deep] = np.where(leaf_child, g + 1, max_level)
        leaf[deep] = -1 - ((b * 8 + k) * 8 + c[:, 0] + 2 * c[:, 1] + 4 * c[:, 2])
    return QueryResult(leaf, level, probes)


def _brick_info(pack, b: np.ndarray) -> np.ndarray:
    """(K, 4) float32 header texels of bricks ``b``."""
    shift = int(pack.uniforms["adf_brick_shifts"]) & 31
    return pack.textures["adf_brick_info"][b >> shift, b & ((1 << shift) - 1)]


def brick_texels(pack, handle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Atlas texels (K, 8, 3) int64 (x, y, z) of the 8 corners of brick-leaf ``handle`` (< 0), and the headers."""
    from ..core.lattice import CORNER_OFFSETS

    h = -1 - np.asarray(handle, dtype=np.int64)
    c, k, b = h & 7, (h >> 3) & 7, h >> 6
    info = _brick_info(pack, b)
    mask, first = info[:, 2].astype(np.int64), info[:, 3].astype(np.int64)
    leaf_child = ((mask >> k) & 1) == 1
    below = ~mask & ((1 << k) - 1) & 255
    cube = np.where(leaf_child, first, first + 1 + _popcount8(below))
    corner = np.where(leaf_child, k, c)
    local = np.stack([corner & 1, (corner >> 1) & 1, corner >> 2], axis=1)
    shifts = int(pack.uniforms["adf_brick_shifts"])
    sx, sy = (shifts >> 5) & 31, (shifts >> 10) & 31
    block = np.stack([cube & ((1 << sx) - 1), (cube >> sx) & ((1 << sy) - 1), (cube >> sx) >> sy], axis=1)
    base = block * 3 + local
    return base[:, None, :] + CORNER_OFFSETS[None], info


def _unorm(v: np.ndarray) -> np.ndarray:
    """float32 of texel values as the shader reads them: a 16-bit unorm texel reads as q / 65535."""
    if v.dtype == np.uint16:
        return (v.astype(np.float64) / 65535.0).astype(np.float32)
    return v.astype(np.float32)


def atlas_fetch(tex: np.ndarray, texel: np.ndarray) -> np.ndarray:
    """(...,) float32 of a 1-channel 3D atlas at (..., 3) texels, as ``texelFetch(...).r`` returns it."""
    return _unorm(tex[texel[..., 2], texel[..., 1], texel[..., 0], 0])


def corner_error_bound(pack, leaf: np.ndarray) -> np.ndarray:
    """(K,) float64 bound on |stored corner - sample| of each leaf handle, from the format alone.

    0 for float32 corners (the hash/grid layouts, ``values='float32'`` bricks). A 16-bit corner
    (brick or coarse leaf) is ``lo + range * q / 65535`` with ``q`` the nearest step: half a step,
    ``range / 131070``, plus the float32 rounding of that sum (a few ulps of ``|lo| + range``).
    """
    leaf = np.asarray(leaf, dtype=np.int64)
    out = np.zeros(len(leaf))
    if int(pack.uniforms.get("adf_brick_level", -1)) < 0 or pack.textures["adf_bricks"].dtype != np.uint16:
        return out
    brick = leaf < 0
    ranges = np.empty((len(leaf), 2))
    if brick.any():
        ranges[brick] = brick_texels(pack, leaf[brick])[1][:, :2]
    if (~brick).any():
        ranges[~brick] = fetch(pack.textures["adf_coarse_info"], leaf[~brick])
    lo, rng = np.abs(ranges[:, 0]), ranges[:, 1]
    return rng / (2 * 65535) + 4 * np.finfo(np.float32).eps * (lo + rng)


def brick_corner_values(pack, handle: np.ndarray) -> np.ndarray:
    """(K, 8) float32 corners of brick leaves: ``lo + range * v`` in float32, as the shader computes it."""
    texel, info = brick_texels(pack, handle)
    v = atlas_fetch(pack.textures["adf_bricks"], texel)
    return (info[:, :1] + info[:, 1:2] * v).astype(np.float32)


def trilinear_weights(t: np.ndarray) -> np.ndarray:
    """(N, 8) trilinear weights of local coordinates (N, 3); corner = dx + 2dy + 4dz."""
    tx, ty, tz = (t[:, i : i + 1] for i in range(3))
    wx = np.concatenate([1 - tx, tx], axis=1)
    wy = np.concatenate([1 - ty, ty], axis=1)
    wz = np.concatenate([1 - tz, tz], axis=1)
    return (wz[:, :, None, None] * wy[:, None, :, None] * wx[:, None, None, :]).reshape(-1, 8)


def sheet_masks(pack, leaf: np.ndarray) -> np.ndarray:
    """(N,) int64 side mask of leaf handles (``adf_sheet_mask``): 0 for a plain leaf or a pack without sheets."""
    from .sheet_masks import lookup

    return lookup(pack.textures["adf_sheet_masks"], pack.uniforms, leaf)


def _sheet_corners(pack, mask: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(K, 8) ``sigma (v + T)`` of sheet leaves (``adf_sheet_corners``)."""
    return side_signs(mask) * (v + float(pack.uniforms["adf_sheet_half"]))


def distance(pack, u: np.ndarray, level, size: float) -> tuple[np.ndarray, QueryResult]:
    """(N,) float64 distance in mesh units (what ``adf_distance`` returns) and the query result."""
    u = np.asarray(u, dtype=np.float64).reshape(-1, 3)
    res = query(pack, u, level)
    t = local_coords(u, res, int(pack.uniforms["adf_max_level"]))
    w = trilinear_weights(t)
    v = corner_values(pack, res.leaf).astype(np.float64)
    d = np.einsum("nc,nc->n", w, v)
    mask = sheet_masks(pack, res.leaf)
    half = float(pack.uniforms.get("adf_sheet_half", 0.0))
    sel = (mask != 0) & (mask < RIM_CODE)
    if sel.any():  # a sheet leaf: min(plain, |trilinear(sigma (v + T))| - T)
        x = np.einsum("nc,nc->n", w[sel], _sheet_corners(pack, mask[sel], v[sel]))
        d[sel] = np.minimum(d[sel], np.abs(x) - half)
    rim = mask >= RIM_CODE
    if rim.any():  # a rim leaf: min(plain, sqrt(x^2 + max(e, 0)^2) - T) (adf_rim_field)
        xe, bits = _rim_corners(pack, mask[rim])
        d[rim] = np.minimum(d[rim], rim_shell_value(w[rim], xe[:, :8], xe[:, 8:16], xe[:, 16:], bits, half))
    outside = np.linalg.norm(u - np.clip(u, 0, 1), axis=1) * size
    return d + outside, res


def gradient(pack, u: np.ndarray, level, size: float) -> tuple[np.ndarray, QueryResult]:
    """(N, 3) float64 gradient in mesh units of the leaf's trilinear interpolant (``adf_gradient``)."""
    u = np.asarray(u, dtype=np.float64).reshape(-1, 3)
    res = query(pack, u, level)
    t = local_coords(u, res, int(pack.uniforms["adf_max_level"]))
    v = corner_values(pack, res.leaf).astype(np.float64)
    mask = sheet_masks(pack, res.leaf)
    half = float(pack.uniforms.get("adf_sheet_half", 0.0))
    sel = np.flatnonzero((mask != 0) & (mask < RIM_CODE))
    if len(sel):  # a sheet leaf where the shell is the min: sign(x) times x's gradient
        w = trilinear_weights(t[sel])
        xc = _sheet_corners(pack, mask[sel], v[sel])
        x = np.einsum("nc,nc->n", w, xc)
        shell = np.abs(x) - half < np.einsum("nc,nc->n", w, v[sel])
        v[sel[shell]] = (xc * np.where(x < 0, -1.0, 1.0)[:, None])[shell]
    g = _corner_gradient(v, t)
    rim = np.flatnonzero(mask >= RIM_CODE)
    if len(rim):  # a rim leaf where the shell is the smaller: its gradient (adf_rim_gradient)
        xe, bits = _rim_corners(pack, mask[rim])
        plain = np.einsum("nc,nc->n", trilinear_weights(t[rim]), v[rim])
        shell, gs = rim_shell_gradient(t[rim], xe[:, :8], xe[:, 8:16], xe[:, 16:], bits, plain, half)
        g[rim[shell]] = gs[shell]
    cell = size / np.left_shift(1, res.level).astype(np.float64)
    return g / cell[:, None], res


def _corner_gradient(v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 3) d/dt (per unit of the cell's edge) of the trilinear interpolant of (N, 8) corners at (N, 3) ``t``."""
    v = v.reshape(-1, 2, 2, 2)  # [dz, dy, dx]
    return np.stack([
        _lerp2(v[:, :, :, 1] - v[:, :, :, 0], t[:, 1], t[:, 2]),
        _lerp2(v[:, :, 1, :] - v[:, :, 0, :], t[:, 0], t[:, 2]),
        _lerp2(v[:, 1, :, :] - v[:, 0, :, :], t[:, 0], t[:, 1]),
    ], axis=1)


def _rim_corners(pack, code: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(records (K, 24), bits (K,))``: rim leaves' ``x``, ``e1``, ``e2`` corners and code bits, by their code in
    ``adf_sheet_masks`` (``adf_rim_corners``)."""
    from .sheet_masks import rim_records

    return rim_records(pack.textures["adf_sheet_masks"], pack.uniforms, code), (code - RIM_CODE) & 3


def _lerp2(face: np.ndarray, s: np.ndarray, r: np.ndarray) -> np.ndarray:
    """Bilinear value of (N, 2, 2) ``face[:, r_index, s_index]`` at (s, r)."""
    low = face[:, 0, 0] * (1 - s) + face[:, 0, 1] * s
    high = face[:, 1, 0] * (1 - s) + face[:, 1, 1] * s
    return low * (1 - r) + high * r
