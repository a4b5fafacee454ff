"""The field exports mesh: sheets' shells at least one voxel thick.

The tracer shows a sheet leaf's shell at any thickness (``core/sheets.py``),
but an export samples the finest lattice and meshes it (marching cubes /
OpenVDB): a shell thinner than a voxel has lattice values of one sign on both
sides of the sheet and cannot be meshed. So exports read the samples with
every corner of a sheet leaf lowered by ``max(T, h/2) - T`` (``T`` the
shell's half thickness, ``h`` a voxel): the shell of the pre-sheet-leaf
builds, one voxel thick, which a voxel straddling the sheet always crosses —
closed shells for sheets, the rest of the field untouched (a closed part
touching a sheet leaf moves by at most half a voxel there).

Rim leaves (``core/rims.py``) are lowered the same way, and their corners
also take ``max(|x| - H, e)`` (``H = max(T, h/2)``): the slab cut flat where
the outline is. ``e`` is the in-plane distance to the outline's lines, linear
along a lattice edge across a straight rim, so the mesher's crossing on that
edge lands on the rim, or within 0.09 voxel of it where the inner corner lies
deeper than ``H`` (its value is then ``-H``, not ``e``): the exported outline
is where the mesh's is, not a cell inside it.
"""

from __future__ import annotations

import numpy as np

from ..core.adf import ADF


def export_field(adf: ADF) -> ADF:
    """``adf`` itself without sheet or rim leaves, else a plain ADF whose sheet-leaf and rim-leaf corners are
    lowered, and whose rim-leaf corners hold the rim (see the module docstring)."""
    if not adf.sheet_count and not adf.rim_count:
        return adf
    lower = max(adf.sheet_half, 0.5 * adf.finest_cell) - adf.sheet_half
    values = adf.sample_value.astype(np.float64)
    shelled = np.concatenate([adf.sheet_leaf, adf.rim_leaf])
    corners = np.unique(adf.leaf_corner[shelled].ravel())
    values[corners] -= lower
    if adf.rim_count:
        # The rim: a slab of half thickness H = T + lower cut where the outline is, max(|x| - H, e), at each
        # rim-leaf corner (the smallest where leaves disagree); its min with the lowered sample keeps a closed part.
        from ..core.sampling import rim_corners, rim_outline

        _, x, e1, e2, code = rim_corners(adf, adf.rim_leaf)
        e = rim_outline(e1, e2, code[:, None])
        box = np.maximum(np.abs(x) - (adf.sheet_half + lower), e)
        rim = np.full(len(values), np.inf)
        np.minimum.at(rim, adf.leaf_corner[adf.rim_leaf].ravel(), box.ravel())
        values = np.minimum(values, rim)
    return ADF(adf.origin, adf.size, adf.max_level, adf.kind, adf.leaf_level, values.astype(np.float32),
               dict(adf.params), dict(adf.info), derived=(adf.leaf_coord, adf.sample_key, adf.leaf_corner))
