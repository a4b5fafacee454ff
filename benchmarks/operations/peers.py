"""The operations report's peers and figures beside the bakes (``benchmark.py`` runs them).

* **Blender's SDF grid nodes** (``blender_peers.py``, one bpy process): the same operation on *Mesh to SDF
  Grid* operands at the bake's finest voxel size — *SDF Grid Boolean* for the booleans, *SDF Grid Offset*
  for offsets, the grid minus its offset for an inward shell, and for the smooth union a union followed by
  *SDF Grid Fillet* (it smooths concave seams by iterations, not by a radius: the count closest to our
  blend is reported). Each grid is read back with the bundled OpenVDB module and sampled trilinearly at
  the very points our bake's error is measured at (``fields.bake.band_samples``), against the same
  reference field. Time: the node tree's evaluation, operands' grids included (ours: the operands'
  builds plus the bake). Memory: OpenVDB's in-memory size against our stored and resident bytes.
* **Against Blender's Exact mesh boolean**: closed generated operands baked, their silhouettes against
  the Exact solver's mesh rasterised by the same cameras (three views).
* **Shell wall thickness**: a closed torus hollowed inward to 2 % of its size, exported with *ADF to
  Mesh* (adaptivity 0); the distance from each outer-skin vertex to the inner skin's triangles against
  the thickness, in finest cells.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..peers import field_error as fe
from ..tradeoff.shapes import ROOT

#: Fillet iteration counts tried for the smooth union (the one closest to the reference is reported).
FILLET_ITERATIONS = (1, 3, 10, 30)
VIEWS = ((1.0, -1.6, 0.9), (-1.4, -0.6, 1.1), (0.3, 1.5, -1.2))


def _save_meshes(meshes, folder: Path) -> list[str]:
    paths = []
    for i, m in enumerate(meshes):
        path = folder / f"operand{i}.npz"
        np.savez(path, vertices=m.vertices, faces=m.faces)
        paths.append(str(path))
    return paths


def run_blender(jobs: list[dict], timeout: float = 1800.0) -> list[dict]:
    """Run ``jobs`` in one bpy process (``blender_peers``); its JSON results."""
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(jobs, fh)
    proc = subprocess.run([sys.executable, "-m", "benchmarks.operations.blender_peers", fh.name], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"blender peers failed: {proc.stderr[-1500:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def grid_error(vdb_path: str, points: np.ndarray, reference: np.ndarray) -> dict:
    """|grid - reference| at ``points`` (the grid sampled trilinearly): max, p99, rms."""
    grid = fe.read_float_grid(vdb_path)
    err = np.abs(fe.sample_grid(grid, points) - reference)
    return {"max": float(err.max()), "p99": float(np.percentile(err, 99)), "rms": float(np.sqrt(np.mean(err**2))),
            "mem_bytes": int(grid.memUsage())}


def sdf_jobs(operation: str, meshes, voxel: float, folder: Path, extra: dict) -> list[dict]:
    """The node jobs of one scene (several for a fillet: one per iteration count)."""
    paths = _save_meshes(meshes, folder)
    base = {"kind": "sdf", "operands": paths, "voxel": voxel, "repeats": 2}
    if operation == "union" and extra.get("blend", 0.0) > 0:
        return [{**base, "operation": "fillet", "iterations": n, "out": str(folder / f"fillet{n}.vdb")}
                for n in FILLET_ITERATIONS]
    job = {**base, "operation": operation, "out": str(folder / f"{operation}.vdb"), **extra}
    if operation in ("offset", "shell"):
        reach = abs(extra.get("distance", 0.0)) + extra.get("thickness", 0.0)
        job["band"] = 3 + int(np.ceil(reach / voxel))  # the band must hold the moved surface
    return [job]


def views(lo: np.ndarray, hi: np.ndarray, size=(256, 256)):
    """Three perspective cameras around the box ``[lo, hi]``."""
    from adf_addon.planning.view import ViewCamera

    centre, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
    return [ViewCamera.perspective(centre + 1.9 * radius * np.asarray(d) / np.linalg.norm(d), centre,
                                   fov_deg=40.0, width=size[0], height=size[1], near=0.01 * radius,
                                   far=10 * radius) for d in VIEWS]


def silhouettes(adf, mesh_vertices, mesh_faces, cams) -> list[dict]:
    """Per camera: the traced ADF against the rasterised mesh (IoU, pixels)."""
    from adf_addon.core import Mesh

    from ..scene import scene as sc

    mesh = Mesh.from_arrays(mesh_vertices, mesh_faces)
    out = []
    for cam in cams:
        size = (cam.width, cam.height)
        a = sc.render_adfs([(adf, None, np.eye(4))], cam, size)
        b = sc.render_meshes([(mesh, np.eye(4))], cam, size)
        c = sc.compare(a, b, cam)
        out.append({"iou": c["iou"], "pixels_adf": c["pixels_a"], "pixels_mesh": c["pixels_b"]})
    return out


def shell_thickness(adf, distance, thickness: float) -> dict:
    """The wall of an inward shell of ``distance``'s mesh, measured on ``adf``'s exported mesh.

    Vertices of the export within a quarter thickness of the original surface are the outer skin,
    within a quarter thickness of ``-thickness`` the inner one; the wall at an outer vertex is its
    distance to the inner skin's triangles. Returns max and p99 of |wall - thickness| in finest cells.
    """
    from adf_addon.core.libigl import igl_module
    from adf_addon.export.to_mesh import adf_to_mesh

    v, f = adf_to_mesh(adf, adaptivity=0.0)
    d = distance.signed(v)
    outer = np.abs(d) <= thickness / 4
    inner = np.abs(d + thickness) <= thickness / 4
    inner_faces = f[inner[f].all(axis=1)]
    igl = igl_module()
    sq, _, _ = igl.point_mesh_squared_distance(np.ascontiguousarray(v[outer]), np.ascontiguousarray(v),
                                              np.ascontiguousarray(inner_faces))
    wall = np.sqrt(sq)
    dev = np.abs(wall - thickness) / adf.finest_cell
    return {"thickness": thickness, "finest_cell": adf.finest_cell, "vertices": int(len(v)),
            "outer_vertices": int(outer.sum()), "inner_vertices": int(inner.sum()),
            "wall_min": float(wall.min()), "wall_max": float(wall.max()),
            "max_cells": float(dev.max()), "p99_cells": float(np.percentile(dev, 99)),
            "unclassified": int(len(v) - outer.sum() - inner.sum())}
