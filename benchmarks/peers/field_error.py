"""The peers' fields measured like ours: OpenVDB grids sampled trilinearly against the exact signed distance.

Two peers make a narrow-band SDF grid of a mesh at a voxel size:

* Blender's *Mesh to SDF Grid* node (``blender_sdf_grid.mesh_to_sdf_grid``, whose grid is saved to a
  ``.vdb`` and read back here);
* OpenVDB's own mesh-to-level-set (``FloatGrid.createLevelSetFromPolygons``, the module Blender bundles:
  :func:`openvdb_module`), timed here.

Either grid is sampled trilinearly (the way an SDF grid is read: between voxel values, index space from
the grid's own transform) at fresh points within two voxels of the surface — the band of two finest
cells our rows use (``core.stats.measure_error``), from the same generator and seed — and compared with
the exact signed distance (``core.distance.SignedDistance``: exact |d|, generalized winding number sign).
So a peer's error includes its distances (the node's are approximate) and its signs (OpenVDB decides
inside by flood fill: open scans may come out inside-out in parts).

Shapes: points (N, 3) float64 world (= mesh) coordinates; grids are ``openvdb.FloatGrid``.
"""

from __future__ import annotations

import glob
import importlib.util
import os
import sys
import time

import numpy as np

#: Grid values are copied in blocks of this many voxels a side (plus one for the trilinear neighbours).
BLOCK = 64


def openvdb_module():
    """The ``openvdb`` module Blender bundles in the bpy wheel (added to ``sys.path`` on first use)."""
    try:
        import openvdb

        return openvdb
    except ImportError:
        pass
    spec = importlib.util.find_spec("bpy")
    roots = list(spec.submodule_search_locations or []) if spec is not None else []
    for root in roots:
        for site in sorted(glob.glob(os.path.join(root, "*", "python", "lib", "python3*", "site-packages"))):
            if glob.glob(os.path.join(site, "openvdb*")):
                sys.path.insert(0, site)
                import openvdb

                return openvdb
    raise ImportError("the openvdb module Blender bundles was not found (is the bpy wheel installed?)")


def sample_grid(grid, points: np.ndarray) -> np.ndarray:
    """(N,) float64: ``grid`` trilinearly interpolated at world ``points`` (N, 3).

    Index coordinates come from the grid's transform (linear: one origin and voxel size), values from
    dense copies of the ``BLOCK``-sized blocks the points fall in (``copyToArray``: inactive voxels read
    as the background, the band's outside value).
    """
    t = grid.transform
    o = np.array(t.worldToIndex((0.0, 0.0, 0.0)), dtype=np.float64)
    e = np.array([t.worldToIndex(tuple(a)) for a in np.eye(3)], dtype=np.float64) - o  # rows: index of unit axes
    u = points @ e + o
    i0 = np.floor(u).astype(np.int64)
    f = u - i0
    block = i0 // BLOCK
    keys, inverse = np.unique(block, axis=0, return_inverse=True)
    out = np.empty(len(points))
    buf = np.empty((BLOCK + 1,) * 3, dtype=np.float32)
    for b, key in enumerate(keys):
        idx = np.flatnonzero(inverse.reshape(-1) == b)
        start = key * BLOCK
        grid.copyToArray(buf, ijk=tuple(int(v) for v in start))
        local = i0[idx] - start
        fx, fy, fz = f[idx, 0], f[idx, 1], f[idx, 2]
        value = np.zeros(len(idx))
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    w = (fx if dx else 1 - fx) * (fy if dy else 1 - fy) * (fz if dz else 1 - fz)
                    value += w * buf[local[:, 0] + dx, local[:, 1] + dy, local[:, 2] + dz]
        out[idx] = value
    return out


def read_float_grid(path: str):
    """The first float grid of a ``.vdb`` file (the SDF grid a peer saved)."""
    vdb = openvdb_module()
    grids, _ = vdb.readAll(path)
    return next(g for g in grids if isinstance(g, vdb.FloatGrid))


def band_error(sample, distance, width: float, n: int, seed: int = 0) -> dict:
    """``{"points", "max", "rms", "p99"}`` of |sample - exact| at fresh points within ``width`` of the surface.

    ``sample(points (k, 3)) -> (k,)``; the points are ``core.stats.near_surface_samples`` of ``n`` draws from
    ``default_rng(seed)``, as ``core.stats.measure_error``'s band.
    """
    from adf_addon.core.stats import near_surface_samples

    pts, exact = near_surface_samples(distance, width, n, np.random.default_rng(seed))
    err = np.abs(sample(pts) - exact)
    if not len(err):
        return {"points": 0, "max": None, "rms": None, "p99": None}
    return {"points": int(len(err)), "max": float(err.max()), "rms": float(np.sqrt(np.mean(err * err))),
            "p99": float(np.percentile(err, 99))}


def openvdb_level_set(vertices: np.ndarray, faces: np.ndarray, voxel: float, half_width: float = 3.0,
                      repeats: int = 1) -> tuple[object, float]:
    """``(grid, seconds)``: OpenVDB's narrow-band level set of the mesh at ``voxel`` (best of ``repeats``)."""
    vdb = openvdb_module()
    points = np.ascontiguousarray(vertices, dtype=np.float32)
    triangles = np.ascontiguousarray(faces, dtype=np.uint32)
    best, grid = float("inf"), None
    for _ in range(max(1, repeats)):
        transform = vdb.createLinearTransform(voxelSize=float(voxel))
        t0 = time.perf_counter()
        grid = vdb.FloatGrid.createLevelSetFromPolygons(points, triangles=triangles, transform=transform,
                                                         halfWidth=float(half_width))
        best = min(best, time.perf_counter() - t0)
    return grid, best
