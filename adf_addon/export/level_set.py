"""A :class:`~.band.Band` as an OpenVDB float level-set grid.

Alignment: voxel ``ijk`` of the grid holds the ADF's value at lattice point
``ijk``, and the grid's linear transform maps index ``ijk`` to
``origin + ijk * voxel_size`` — the lattice point's own mesh-space position.
OpenVDB samples sit at voxel *centres* (index-space integers), so the grid's
zero level is the ADF's zero level, with no half-voxel shift — as OpenVDB's
tools, Houdini and Blender 5.0 read it. Blender 4.5 reads voxel values as
cell centres (its Volume to Mesh puts voxel ``ijk`` at ``ijk + 0.5``, measured);
the add-on's Volume object compensates there
(:data:`adf_addon.blender.export_ops.HALF_VOXEL_SHIFT`), the file stays exact.

The band's voxels become active; everything else is inactive background
``+half_width * voxel_size``, and OpenVDB's ``signedFloodFill`` turns the
inactive voxels and tiles enclosed by the band into ``-background`` — the
standard narrow-band level set (``GRID_LEVEL_SET``) Houdini, Blender and
OpenVDB's own tools expect.
"""

from __future__ import annotations

import numpy as np

from . import openvdb_module
from .band import Band

#: Edge of the dense blocks the band is copied through (``copyFromArray`` is
#: the one bulk write the Python module has; 32 = 4 x 4 x 4 OpenVDB leaves).
BLOCK = 32


def index_to_world(origin, voxel_size: float) -> list[list[float]]:
    """The grid's 4x4 index→world matrix (OpenVDB row-vector convention: translation last row)."""
    h = float(voxel_size)
    ox, oy, oz = (float(x) for x in origin)
    return [[h, 0.0, 0.0, 0.0], [0.0, h, 0.0, 0.0], [0.0, 0.0, h, 0.0], [ox, oy, oz, 1.0]]


def band_grid(band: Band, background: float, name: str = "density", shift: float = 0.0):
    """An ``openvdb.FloatGrid`` level set of ``band.value - shift``.

    Args:
        band: the ADF's narrow band (see :mod:`.band`).
        background: the (positive) outside value, e.g. ``half_width * voxel_size``;
            band values are clamped into ``(-background, background)``.
        name: the grid's name (Blender lists grids by name; its Volume to Mesh
            modifier picks ``density`` by default).
        shift: subtracted from every value (meshing an iso level as the grid's level 0).
    """
    vdb = openvdb_module.load()
    grid = vdb.FloatGrid(float(background))
    grid.name = name
    grid.gridClass = vdb.GridClass.LEVEL_SET
    grid.transform = vdb.createLinearTransform(index_to_world(band.origin, band.voxel_size))
    if len(band) == 0:
        return grid
    # Strictly inside (-bg, bg): a band value equal to the background would be dropped as inactive.
    limit = np.nextafter(np.float32(background), np.float32(0))
    value = np.clip(band.value.astype(np.float32) - np.float32(shift), -limit, limit)
    ijk = band.ijk.astype(np.int64)
    block = ijk // BLOCK
    order = np.lexsort((block[:, 2], block[:, 1], block[:, 0]))
    block, ijk, value = block[order], ijk[order], value[order]
    starts = np.flatnonzero(np.r_[True, np.any(block[1:] != block[:-1], axis=1)])
    ends = np.r_[starts[1:], len(block)]
    dense = np.empty((BLOCK, BLOCK, BLOCK), dtype=np.float32)
    for s, e in zip(starts, ends, strict=True):
        corner = block[s] * BLOCK
        dense.fill(np.float32(background))
        local = ijk[s:e] - corner
        dense[local[:, 0], local[:, 1], local[:, 2]] = value[s:e]
        grid.copyFromArray(dense, ijk=tuple(int(c) for c in corner), tolerance=0.0)
    grid.signedFloodFill()
    return grid
