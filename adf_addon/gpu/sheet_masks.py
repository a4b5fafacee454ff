"""``adf_sheet_masks``: the side masks of an ADF's sheet leaves, by leaf handle (``core/sheets.py``).

One R32F texel per leaf handle, rows of :data:`WIDTH` (the GLSL's
``ADF_SHEET_WIDTH``), holding the 8-bit mask as an exact float (0: a plain
leaf). Texel of a handle ``h``: ``h`` itself for ``h >= 0`` (a leaf of the
hash/grid layouts, a coarse leaf of the brick layout, in its own order);
``adf_sheet_split - 1 - h`` for a brick leaf (``h < 0``, whose ``-1 - h`` is
``(brick * 8 + child) * 8 + corner``, dense per brick). An ADF without sheet
leaves gets a 1-texel texture and ``adf_sheet_split = -1``, which the shader
reads as "no sheet leaves" without fetching anything: a closed mesh's frame
costs nothing more.
"""

from __future__ import annotations

import numpy as np

from ..core.adf import ADF
from .texture_layout import MAX_2D_SIDE, TextureLimitError

#: Row width of ``adf_sheet_masks`` (a power of two: the shader splits a texel index with a shift and a mask).
WIDTH = 4096
SHIFT = 12


def sheet_mask_texture(adf: ADF, handle: np.ndarray | None = None, split: int = 0):
    """``(texture (H, WIDTH, 1) float32, uniforms)`` for ``adf``'s sheet leaves.

    Args:
        handle: (K,) int64 leaf handle of each sheet leaf (``adf.sheet_leaf`` in order); None: the
            leaf index itself (hash/grid layouts).
        split: first texel of the brick leaves' handles (brick layout: the coarse leaf count).
    """
    if not adf.sheet_count:
        return np.zeros((1, 1, 1), dtype=np.float32), {"adf_sheet_split": -1, "adf_sheet_half": 0.0}
    h = adf.sheet_leaf.astype(np.int64) if handle is None else np.asarray(handle, dtype=np.int64)
    texel = np.where(h >= 0, h, split - 1 - h)
    rows = int(texel.max()) // WIDTH + 1
    if rows > MAX_2D_SIDE:
        raise TextureLimitError(f"sheet masks: {int(texel.max()) + 1} texels do not fit a {WIDTH}-wide texture")
    tex = np.zeros(rows * WIDTH, dtype=np.float32)
    tex[texel] = adf.sheet_mask
    return tex.reshape(rows, WIDTH, 1), {"adf_sheet_split": int(split), "adf_sheet_half": float(adf.sheet_half)}
