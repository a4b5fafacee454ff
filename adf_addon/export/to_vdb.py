"""ADF → OpenVDB level set written as ``.vdb``.

The grid (see :mod:`.level_set`): float, class level set, voxel size = the
ADF's finest cell, background = ``half_width`` x voxel size, voxel ``ijk``
at the ADF's lattice point ``ijk`` so the grid's zero level *is* the ADF's
(caps over a scan's holes included: see :mod:`.band`). The file is written
to a temporary name and renamed, so a failure leaves any previous file.
"""

from __future__ import annotations

import math
import os
import time

from ..core.adf import ADF
from ..core.errors import ADFError, ParameterError
from . import openvdb_module
from .band import narrow_band
from .level_set import band_grid
from .mesh_file import check_output_path

#: OpenVDB's own default narrow-band half-width (voxels).
DEFAULT_HALF_WIDTH = 3.0
#: Level sets are named "surface" by convention (Houdini's VDB from Polygons; OpenVDB's tools).
GRID_NAME = "surface"


def adf_to_vdb(adf: ADF, path: str, half_width: float = DEFAULT_HALF_WIDTH, *, name: str = GRID_NAME,
               progress=None) -> dict:
    """Write ``adf`` as a narrow-band level set to ``path`` (``.vdb``).

    Args:
        adf: the field.
        path: the output file (its folder must exist and be writable).
        half_width: band half-width in voxels (>= 1); the background is ``half_width * voxel_size``.
        name: the grid's name.
        progress: optional ``progress(phase, fraction)``; may raise to cancel.

    Returns:
        ``{"path", "grid", "voxel_size", "half_width", "background", "active_voxels", "bytes",
        "index_bbox", "seconds"}``.
    """
    t0 = time.perf_counter()
    half_width = float(half_width)
    if not (math.isfinite(half_width) and 1.0 <= half_width <= 64.0):
        raise ParameterError(f"half-width must be between 1 and 64 voxels, got {half_width!r}")
    path = check_output_path(path, (".vdb",))
    vdb = openvdb_module.load()
    report = progress or (lambda phase, fraction: None)
    report("band", 0.0)
    band = narrow_band(adf, 0.0, half_width)
    if len(band) == 0:
        raise ADFError("the ADF has no zero level set (all its samples have the same sign): nothing to export")
    report("grid", 0.5)
    background = half_width * adf.finest_cell
    grid = band_grid(band, background, name=name)
    grid["adf_kind"] = adf.kind
    grid["adf_max_level"] = int(adf.max_level)
    report("write", 0.8)  # the last point where a cancel (raised by ``progress``) can stop the export
    tmp = f"{path}.tmp-{os.getpid()}.vdb"
    try:
        vdb.write(tmp, [grid])
        os.replace(tmp, path)
    except (OSError, RuntimeError) as exc:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise ADFError(f"cannot write {path}: {exc}") from None
    # No progress report after the write: a cancel from here on would leave a file that the
    # caller believes was not written.
    lo, hi = grid.evalActiveVoxelBoundingBox()
    return {
        "path": path,
        "grid": name,
        "voxel_size": adf.finest_cell,
        "half_width": half_width,
        "background": background,
        "active_voxels": int(grid.activeVoxelCount()),
        "bytes": os.path.getsize(path),
        "index_bbox": [list(map(int, lo)), list(map(int, hi))],
        "seconds": time.perf_counter() - t0,
    }
