"""Outputs benchmark: ADF → mesh and ADF → .vdb against Blender's Voxel Remesh and Mesh to SDF Grid → Grid to Mesh.

For each shared mesh, a level-8 surface ADF (default threshold), then in the same run and at the
same voxel size (the ADF's finest cell):

* ours: ``adf_to_mesh`` at several adaptivities (seconds = median of repeats, triangles, watertight /
  manifold, distances both ways with caps over holes apart), offset shells at ±2 cells,
  ``adf_to_vdb`` (seconds, bytes vs the ADF's bytes, active voxels) and the written file read
  back with openvdb and meshed at level 0 (vertices within 1 voxel of the input);
* Blender (``blender_peers.py`` in its own bpy process): Voxel Remesh, Mesh to SDF Grid → Grid
  to Mesh, and our .vdb loaded as a Volume and meshed by Volume to Mesh (bounds vs the input).

    .venv/bin/python -m benchmarks.outputs           # bunny + Spot, level 8 -> docs/benchmarks/outputs.{json,md}
    .venv/bin/python -m benchmarks.outputs --quick   # Spot, level 6, fewer samples (the test suite)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..common import provenance
from . import metrics
from .report import write_report

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "meshes"
OUT = ROOT / "docs" / "benchmarks"
MESHES = {"bunny": "stanford-bunny.obj", "spot": "spot.obj"}


def _median_time(fn, repeats: int):
    times, result = [], None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def _cap_faces(input_mesh, v, f, cell):
    """(F,) bool: output faces whose centroid lies on a cap over a hole (see :mod:`.metrics`)."""
    centre = v[f].mean(axis=1)
    _, c = metrics.closest(centre, *input_mesh)
    return metrics.on_cap(c, metrics.boundary_samples(*input_mesh, cell / 20), cell / 20)


def _peers(mesh_path, h, vdb_path, tmp, repeats):
    out = Path(tmp) / "peers.npz"
    args = [sys.executable, str(ROOT / "benchmarks" / "outputs" / "blender_peers.py"), str(mesh_path),
            "--voxel-size", repr(h), "--vdb", str(vdb_path), "--out", str(out), "--repeats", str(repeats)]
    proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(f"blender_peers.py failed: {proc.stderr[-2000:]}")
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    data = np.load(out)
    meshes = {k[:-2]: (data[k], data[k[:-2] + "_f"]) for k in data.files if k.endswith("_v")}
    return info, meshes


def run_mesh(name, filename, level, adaptivities, n_samples, repeats, tmp, pictures_dir):
    from adf_addon.core import BuildParams, Mesh, build
    from adf_addon.export import openvdb_module
    from adf_addon.export.mesh_check import check_mesh
    from adf_addon.export.to_mesh import adf_to_mesh
    from adf_addon.export.to_vdb import adf_to_vdb

    mesh = Mesh.from_file(SHARED / filename)
    inp = (mesh.vertices, mesh.faces)
    t0 = time.perf_counter()
    adf = build(mesh, BuildParams(kind="surface", max_level=level))
    row = {"mesh": name, "input_triangles": int(len(mesh.faces)), "level": level,
           "build_seconds": time.perf_counter() - t0, "voxel_size": adf.finest_cell,
           "adf_bytes": adf.bytes_stored()["total"], "ours": [], "shells": []}
    h = adf.finest_cell
    kept = {}
    for a in adaptivities:
        seconds, (v, f) = _median_time(lambda a=a: adf_to_mesh(adf, 0.0, a), repeats)
        checks = check_mesh(v, f)
        row["ours"].append({"adaptivity": a, "seconds": seconds, "triangles": int(len(f)),
                            "watertight": checks["watertight"], "manifold": checks["manifold"],
                            "outward": checks["outward"], **metrics.compare(inp, (v, f), h, n=n_samples)})
        kept[a] = (v, f)
    shells = {}
    for cells in (2.0, -2.0):
        v, f = adf_to_mesh(adf, cells * h, adaptivities[min(1, len(adaptivities) - 1)])
        shells[cells] = (v, f)
        checks = check_mesh(v, f)
        row["shells"].append({"iso_cells": cells, "triangles": int(len(f)), "watertight": checks["watertight"],
                              "manifold": checks["manifold"], **metrics.shell_distance(inp, v, h, cells)})
    vdb_path = Path(tmp) / f"{name}.vdb"
    seconds, info = _median_time(lambda: adf_to_vdb(adf, vdb_path), repeats)
    vdb = openvdb_module.load()
    grid = vdb.readAll(str(vdb_path))[0][0]
    points = np.asarray(grid.convertToPolygons(0.0, 0.0)[0], np.float64)
    row["vdb"] = {"seconds": seconds, "bytes": info["bytes"], "active_voxels": info["active_voxels"],
                  "bytes_over_adf": info["bytes"] / row["adf_bytes"], "grid_class": str(grid.gridClass),
                  "level0_vertices_within_1_voxel": metrics.vertices_within(inp, points, h, 1.0)}
    peer_info, peer_meshes = _peers(SHARED / filename, h, vdb_path, tmp, repeats)
    row["blender"] = peer_info
    for key in ("voxel_remesh", "sdf_grid_to_mesh"):
        v, f = peer_meshes[key]
        if len(f):
            checks = check_mesh(v, f)
            row["blender"][key].update(watertight=checks["watertight"], manifold=checks["manifold"],
                                       **metrics.compare(inp, (v, f), h, n=n_samples))
        else:
            row["blender"][key].update(watertight=False, manifold=False)
    default = kept[adaptivities[min(1, len(adaptivities) - 1)]]
    row["speed_ratio_vs_voxel_remesh"] = (row["ours"][min(1, len(adaptivities) - 1)]["seconds"]
                                          / peer_info["voxel_remesh"]["seconds"])
    if pictures_dir is not None:
        row["pictures"] = _pictures(name, inp, default, peer_meshes, h, pictures_dir)
        row["pictures"].append(_shell_picture(name, inp, default, shells, h, pictures_dir))
    return row


def _pictures(name, inp, ours, peers, h, folder):
    from .pictures import panel

    cap = _cap_faces(inp, *ours, h)
    colour = np.where(cap[:, None], np.array([0.95, 0.55, 0.3]), np.array([0.78, 0.78, 0.78]))
    path = Path(folder) / f"outputs-{name}.png"
    view = {"azimuth": 30.0, "elevation": -25.0} if name == "bunny" else {"azimuth": 40.0, "elevation": 15.0}
    panel(path, [
        ("input (open)" if name == "bunny" else "input", *inp, None),
        ("ADF to Mesh (caps orange)", *ours, colour),
        ("Voxel Remesh", *peers["voxel_remesh"], None),
        ("Mesh to SDF Grid → Grid to Mesh", *peers["sdf_grid_to_mesh"], None),
    ], **view)
    return [path.name]


def _shell_picture(name, inp, ours, shells, h, folder):
    from .pictures import sections

    path = Path(folder) / f"outputs-{name}-shells.png"
    sections(path, [("input", *inp, "black"), ("iso 0", *ours, "tab:blue"),
                    ("iso +2 cells", *shells[2.0], "tab:red"), ("iso −2 cells", *shells[-2.0], "tab:green")],
             axis=2, title=f"{name}: section z = middle; shells ±2 finest cells ({2 * h:.3g})")
    return path.name


def run_scaling(filename, levels, repeats):
    """ADF to Mesh (default adaptivity) across max levels: band size, seconds, triangles, closed."""
    from adf_addon.core import BuildParams, Mesh, build
    from adf_addon.export.band import narrow_band
    from adf_addon.export.mesh_check import check_mesh
    from adf_addon.export.to_mesh import adf_to_mesh

    mesh = Mesh.from_file(SHARED / filename)
    rows = []
    for level in levels:
        adf = build(mesh, BuildParams(kind="surface", max_level=level))
        band_seconds, band = _median_time(lambda adf=adf: narrow_band(adf, 0.0, 3.0), repeats)
        seconds, (v, f) = _median_time(lambda adf=adf: adf_to_mesh(adf), repeats)
        checks = check_mesh(v, f)
        rows.append({"level": level, "leaves": adf.leaf_count, "band_points": len(band),
                     "band_seconds": band_seconds, "mesh_seconds": seconds, "triangles": int(len(f)),
                     "watertight": checks["watertight"], "manifold": checks["manifold"]})
    return {"mesh": filename, "rows": rows}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.quick:
        plan = {"meshes": {"spot": MESHES["spot"]}, "level": 6, "adaptivities": (0.0, 0.1), "samples": 20_000,
                "repeats": 1}
    else:
        plan = {"meshes": MESHES, "level": 8, "adaptivities": (0.0, 0.1, 0.3, 0.6), "samples": 200_000,
                "repeats": 3}
    load_before = os.getloadavg()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, filename in plan["meshes"].items():
            rows.append(run_mesh(name, filename, plan["level"], plan["adaptivities"], plan["samples"],
                                 plan["repeats"], tmp, out))
        scaling = None if args.quick else run_scaling(MESHES["bunny"], (7, 8, 9), plan["repeats"])
    from adf_addon.export import openvdb_module

    doc = {
        "scaling": scaling,
        "plan": {k: v for k, v in plan.items() if k != "meshes"} | {"meshes": list(plan["meshes"])},
        "rows": rows,
        "load_average": {"before": load_before, "after": os.getloadavg()},
        "versions": provenance.versions(("numpy", "libigl", "trimesh", "bpy")) | {"openvdb": openvdb_module.version()},
        "git": provenance.git_revision(),
        "machine": provenance.machine(),
    }
    stem = "outputs-quick" if args.quick else "outputs"
    (out / f"{stem}.json").write_text(json.dumps(doc, indent=1))
    write_report(doc, out / f"{stem}.md")
    print(f"wrote {out / stem}.json and .md")
