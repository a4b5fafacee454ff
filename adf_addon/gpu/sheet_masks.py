"""``adf_sheet_masks``: the side masks of an ADF's sheet leaves, by leaf handle (``core/sheets.py``).

Every leaf handle ``h`` has a linear index ``i``: ``h`` itself for ``h >= 0``
(a leaf of the hash/grid layouts, a coarse leaf of the brick layout, in its
own order) and ``adf_sheet_split - 1 - h`` for a brick leaf (``h < 0``, whose
``-1 - h`` is ``(brick * 8 + child) * 8 + corner``). Sheet leaves are few and
clustered, so the masks are stored sparsely, in blocks of :data:`BLOCK`
indices: one R32F texture, rows of :data:`WIDTH` texels (the GLSL's
``1 << ADF_SHEET_SHIFT``), holds

* texels ``[0, adf_sheet_table)``: per block of 64 indices, 0 when none of
  them is a sheet leaf, else ``1 + k``: the block's masks are the ``k``-th
  64-texel run after the table;
* then the runs: the 8-bit mask of each index (0: a plain leaf), or for a
  *rim leaf* (``core/rims.py``) :data:`RIM_CODE` + 4 × its row ``r`` + its
  ``rim_code`` bits (mixed, concave);
* from ``adf_rim_base``: 24 texels per rim leaf, its ``x``, ``e1`` and ``e2``
  at corners 0..7.

So a level-8 mesh costs 4 bytes per 64 leaf handles plus 256 bytes per block
holding a sheet leaf (a dense copy would cost 4 bytes per handle: megabytes
for the bunny's two sheet triangles). An ADF without sheet leaves gets a
1-texel texture and ``adf_sheet_split = -1``: the shader's sheet path is not
even compiled in (``shading.interface.sheets_variant``).
"""

from __future__ import annotations

import numpy as np

from ..core.adf import ADF, RIM_VALUES
from .texture_layout import MAX_2D_SIDE, MAX_EXACT_INT, TextureLimitError

#: Row width of ``adf_sheet_masks`` (a power of two: the shader splits a texel index with a shift and a mask).
WIDTH = 4096
SHIFT = 12
#: Indices per block of the sparse table (the shader's ``>> 6`` and ``& 63``).
BLOCK = 64
#: A rim leaf's code: ``RIM_CODE + 4 r + bits`` (above every side mask), r its row in ``adf.rim_value`` and
#: ``bits`` its ``adf.rim_code`` (mixed, concave); the shader's ``ADF_RIM_CODE``.
RIM_CODE = 256
#: Texels of one rim leaf's record: ``x``, ``e1``, ``e2`` at its 8 corners (``core/rims.py``).
RIM_TEXELS = RIM_VALUES


def sheet_mask_texture(adf: ADF, handle_of=None, split: int = 0, handles: int | None = None):
    """``(texture (H, WIDTH, 1) float32, uniforms)`` for ``adf``'s sheet leaves and rim leaves.

    Args:
        handle_of: maps (K,) leaf indices to their int64 leaf handles; None: the leaf index itself
            (hash/grid layouts).
        split: first index of the brick leaves' handles (brick layout: the coarse leaf count).
        handles: how many linear indices exist (default: the leaf count; brick layout: coarse + 64 per brick).
    """
    if not adf.sheet_count and not adf.rim_count:
        return (np.zeros((1, 1, 1), dtype=np.float32),
                {"adf_sheet_split": -1, "adf_sheet_table": 0, "adf_sheet_half": 0.0, "adf_rim_base": 0})
    leaf = np.concatenate([adf.sheet_leaf, adf.rim_leaf]).astype(np.int64)
    # A sheet leaf's value is its side mask (1..254); rim leaf r's is RIM_CODE + 4 r + its code bits (r: its record).
    rim_code = RIM_CODE + 4 * np.arange(adf.rim_count, dtype=np.int64) + adf.rim_code.astype(np.int64)
    code = np.concatenate([adf.sheet_mask.astype(np.int64), rim_code])
    h = leaf if handle_of is None else np.asarray(handle_of(leaf), dtype=np.int64)
    index = np.where(h >= 0, h, split - 1 - h)
    count = int(adf.leaf_count if handles is None else handles)
    table = -(-max(count, int(index.max()) + 1) // BLOCK)
    blocks, run = np.unique(index // BLOCK, return_inverse=True)
    rim_base = table + BLOCK * len(blocks)
    total = rim_base + RIM_TEXELS * adf.rim_count
    if total >= MAX_EXACT_INT or -(-total // WIDTH) > MAX_2D_SIDE:
        raise TextureLimitError(f"sheet masks: {total} texels do not fit the float texture limits")
    tex = np.zeros(-(-total // WIDTH) * WIDTH, dtype=np.float32)
    tex[blocks] = 1 + np.arange(len(blocks))
    tex[table + BLOCK * run + index % BLOCK] = code
    tex[rim_base:total] = adf.rim_value.reshape(-1)
    uniforms = {"adf_sheet_split": int(split), "adf_sheet_table": int(table), "adf_sheet_half": float(adf.sheet_half),
                "adf_rim_base": int(rim_base)}
    return tex.reshape(-1, WIDTH, 1), uniforms


def rim_records(texture: np.ndarray, uniforms: dict, code: np.ndarray) -> np.ndarray:
    """(K, 24) float64 records of rim-leaf codes (>= :data:`RIM_CODE`), as the shader's ``adf_rim_corners`` reads."""
    flat = texture.reshape(-1)
    first = int(uniforms["adf_rim_base"]) + RIM_TEXELS * ((np.asarray(code, dtype=np.int64) - RIM_CODE) >> 2)
    return flat[first[:, None] + np.arange(RIM_TEXELS)].astype(np.float64)


def lookup(texture: np.ndarray, uniforms: dict, handle: np.ndarray) -> np.ndarray:
    """(N,) int64 codes of leaf handles (a side mask, a rim code or 0), exactly as ``adf_sheet_mask`` reads them."""
    handle = np.asarray(handle, dtype=np.int64)
    split = int(uniforms.get("adf_sheet_split", -1))
    if split < 0:
        return np.zeros(len(handle), dtype=np.int64)
    flat = texture.reshape(-1)
    index = np.where(handle >= 0, handle, split - 1 - handle)
    table = int(uniforms["adf_sheet_table"])
    block = np.minimum(index // BLOCK, table - 1)
    slot = flat[block].astype(np.int64)
    at = np.where(slot > 0, table + BLOCK * (slot - 1) + index % BLOCK, 0)
    return np.where((slot > 0) & (index // BLOCK < table), flat[at].astype(np.int64), 0)
