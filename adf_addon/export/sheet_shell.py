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
"""

from __future__ import annotations

import numpy as np

from ..core.adf import ADF


def export_field(adf: ADF) -> ADF:
    """``adf`` itself without sheet leaves, else a plain ADF whose sheet-leaf corners are lowered (see above)."""
    if not adf.sheet_count:
        return adf
    lower = max(adf.sheet_half, 0.5 * adf.finest_cell) - adf.sheet_half
    values = adf.sample_value.astype(np.float64)
    corners = np.unique(adf.leaf_corner[adf.sheet_leaf])
    values[corners] -= lower
    return ADF(adf.origin, adf.size, adf.max_level, adf.kind, adf.leaf_level, values.astype(np.float32),
               dict(adf.params), dict(adf.info), derived=(adf.leaf_coord, adf.sample_key, adf.leaf_corner))
