"""GPU memory benchmark: bytes, frame time and error of every GPU layout, OpenVDB at equal error, .blend size.

    .venv/bin/python -m benchmarks.gpu_memory            # full run (by hand, ~10 min on 2 shared cores)
    .venv/bin/python -m benchmarks.gpu_memory --quick    # small subset (CI, well under a minute)

Writes ``docs/benchmarks/gpu-memory.json`` and ``docs/benchmarks/gpu-memory.md``
(``--quick`` writes to ``--out``, default a temporary folder, never the docs).

* **Layouts** (per mesh, level-8 surface ADFs of the render benchmark's threshold):
  GPU bytes per texture and per leaf of ``hash`` (the seed's, stored by the add-on
  before), ``grid``, ``brick`` with 16-bit samples (the default now) and ``brick``
  with float32 samples, without and with smooth normals; frame times of all four
  traced round-robin in this one process (so their ratios share the load), the
  images against ``grid``'s (silhouette IoU, hit distance); the quantisation error
  of the 16-bit bricks at 200k points against the float32 oracle, with its bound.
* **OpenVDB at equal band error**: the trade-off sweep's rows
  (``docs/benchmarks/tradeoff.json``) priced in the brick layout from their octree
  counts (:func:`adf_addon.gpu.bricks.layout_bytes`, equal to the packer's bytes),
  against Blender's Mesh to SDF Grid (``file_mem_bytes``) of the same voxel size.
* **.blend size** of 20 Suzannes + 20 UV spheres at level 7 built by one *Build ADF*,
  per layout, reopened and redrawn (:mod:`.blend_size`, in a bpy subprocess).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..common import provenance

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "meshes"
DOCS = ROOT / "docs" / "benchmarks"
#: The render benchmark's threshold: 1e-4 mesh units on the 0.155-wide bunny, relative to the extent.
RELATIVE_ERROR = 1e-4 / 0.155
SHARED_MESHES = ("bunny", "spot", "suzanne", "teapot")
#: Packs compared: name -> pack() keyword arguments.
LAYOUTS = {
    "hash": {"layout": "hash"},
    "grid": {"layout": "grid"},
    "brick": {"layout": "brick"},
    "brick-f32": {"layout": "brick", "values": "float32"},
}


@dataclass
class Plan:
    meshes: dict = field(default_factory=lambda: {
        "bunny": str(SHARED / "stanford-bunny.obj"), "spot": str(SHARED / "spot.obj"),
        "suzanne": str(SHARED / "suzanne.obj"), "teapot": str(SHARED / "teapot.obj"), "torus": "demo:torus",
    })
    level: int = 8
    pixels: int = 512
    views: tuple = ("iso", "front", "oblique")
    rounds: int = 5
    error_points: int = 200_000
    blend: dict = field(default_factory=lambda: {"suzannes": 20, "spheres": 20, "level": 7})


QUICK = Plan(meshes={"torus": "demo:torus"}, level=5, pixels=96, views=("iso",), rounds=2, error_points=20_000,
             blend={"suzannes": 1, "spheres": 1, "level": 4})


def oblique_camera(mesh, aspect: float = 1.0):
    """The issue's oblique view: 35 deg vertical FOV, looking at the bounding-box centre along
    (0.3, -1, 0.4), at 1.05x the distance that fits the bounding sphere, z up."""
    from adf_addon.shading import camera as cam

    lo, hi = (np.asarray(b, dtype=np.float64) for b in mesh.bounds)
    centre, radius = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
    fov = 35.0
    d = np.array([0.3, -1.0, 0.4])
    d /= np.linalg.norm(d)
    dist = 1.05 * radius / np.sin(np.radians(fov) / 2)
    eye = centre - d * dist
    view = cam.look_at(eye, centre, (0.0, 0.0, 1.0))
    return cam.Camera(view=view, projection=cam.perspective(fov, aspect, dist - 2 * radius if dist > 2 * radius
                                                             else 0.01 * dist, dist + 2 * radius))


def _cameras(mesh, views) -> dict:
    from adf_addon.shading import camera as cam

    lo, hi = mesh.bounds
    return {v: oblique_camera(mesh) if v == "oblique" else cam.frame_bounds(lo, hi, v, aspect=1.0) for v in views}


def _error(adf, packs, points: int, seed: int = 0) -> dict:
    """Quantisation error of the 16-bit bricks: GPU model vs the float32-corner oracle, in finest cells."""
    from adf_addon.gl.conformance import boundary_points
    from adf_addon.gpu import query_model

    rng = np.random.default_rng(seed)
    u = np.concatenate([rng.random((points // 2, 3)), boundary_points(adf, points - points // 2, rng)])
    u = u.astype(np.float32).astype(np.float64)
    ref, _ = query_model.distance(packs["brick-f32"], u, 1, adf.size)
    d, res = query_model.distance(packs["brick"], u, 1, adf.size)
    bound = query_model.corner_error_bound(packs["brick"], res.leaf)
    near = np.abs(ref) < 2 * adf.finest_cell
    err = np.abs(d - ref) / adf.finest_cell
    return {"points": len(u), "max_cells": float(err.max()), "p99_cells": float(np.percentile(err, 99)),
            "near_surface_max_cells": float(err[near].max()) if near.any() else None,
            "bound_max_cells": float(bound.max() / adf.finest_cell), "within_bound": bool(np.all(err * adf.finest_cell
                                                                                               <= bound + 1e-12))}


def _image_diff(a, b, adf) -> dict:
    both = a.hit_mask & b.hit_mask
    union = (a.hit_mask | b.hit_mask).sum()
    gap = np.linalg.norm((a.hit - b.hit)[both][:, :3], axis=1) * adf.size / adf.finest_cell if both.any() else []
    return {"iou": float(both.sum() / union) if union else 1.0,
            "hit_distance_max_cells": float(np.max(gap)) if len(gap) else 0.0,
            "hit_distance_p99_cells": float(np.percentile(gap, 99)) if len(gap) else 0.0}


def measure_mesh(name: str, spec: str, plan: Plan) -> dict:
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import BuildParams, build
    from adf_addon.gl.metrics import trace_metrics
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.gpu import pack
    from adf_addon.shading.trace_settings import TraceSettings

    mesh = load_mesh(spec)
    lo, hi = mesh.bounds
    t0 = time.perf_counter()
    adf = build(mesh, BuildParams(kind="surface", max_level=plan.level, error=RELATIVE_ERROR * float((hi - lo).max())))
    build_s = time.perf_counter() - t0
    packs, nbytes = {}, {}
    for key, kw in LAYOUTS.items():
        t = time.perf_counter()
        packs[key] = pack(adf, **kw)
        with_normals = pack(adf, normals=True, **kw)
        nbytes[key] = {"textures": packs[key].bytes, "per_leaf": packs[key].bytes["total"] / adf.leaf_count,
                       "with_normals_per_leaf": with_normals.bytes["total"] / adf.leaf_count,
                       "pack_seconds": time.perf_counter() - t}
    renderers = {key: TraceRenderer(adf, pack=pk) for key, pk in packs.items()}
    cams = _cameras(mesh, plan.views)
    size = (plan.pixels, plan.pixels)
    settings = TraceSettings()
    times = {key: {v: [] for v in cams} for key in renderers}
    images = {}
    try:
        for _ in range(plan.rounds):
            for v, camera in cams.items():
                for key, r in renderers.items():
                    img = r.render(camera, size, settings)
                    times[key][v].append(img.gpu_seconds)
                    images[(key, v)] = img
        frames = {}
        for key in renderers:
            per_view = {}
            for v in cams:
                m = trace_metrics(images[(key, v)].stats)
                per_view[v] = {"frame_seconds": statistics.median(times[key][v]),
                               "ratio_to_grid": statistics.median(
                                   [a / b for a, b in zip(times[key][v], times["grid"][v], strict=True)]),
                               "mean_iterations": m["mean_iterations"], "capped_pixels": m["capped_pixels"],
                               "hit_pixels": m["hit_pixels"], "mean_probes": m["mean_probes"],
                               "vs_grid": _image_diff(images[(key, v)], images[("grid", v)], adf)}
            frames[key] = per_view
    finally:
        for r in renderers.values():
            r.release()
    return {
        "name": name, "leaves": adf.leaf_count, "samples": adf.sample_count, "max_level": adf.max_level,
        "finest_cell": adf.finest_cell, "eps_cells": settings.eps_mesh(adf) / adf.finest_cell,
        "build_seconds": build_s, "bytes": nbytes, "frames": frames, "bricks": packs["brick"].stats,
        "error": _error(adf, packs, plan.error_points),
    }


def peer_rows(tradeoff_json: Path) -> list[dict]:
    """OpenVDB (Mesh to SDF Grid) vs our cheapest ADF of the same band error, GPU bytes in each layout."""
    from adf_addon.gpu.bricks import layout_bytes

    from ..tradeoff import analysis as ta

    data = json.loads(tradeoff_json.read_text())
    out = []
    for p in data["blender"]:
        if p["name"] not in SHARED_MESHES or not p.get("grid_mem_bytes"):
            continue
        err, source = ta.peer_error(data, p["name"], p["level"])
        if err is None:
            continue
        meeting = [r for r in ta.measured(data["rows"]) if r["name"] == p["name"]
                   and r["error"]["band"]["max"] is not None and r["error"]["band"]["max"] <= err]
        if not meeting:
            continue

        def brick(r):
            return layout_bytes(r["max_level"], r["cells_per_level"], r["leaves_per_level"])

        stored_pick = min(meeting, key=lambda r: r["bytes_total"])  # the trade-off report's own pick
        gpu_pick = min(meeting, key=brick)
        vdb = p["grid_mem_bytes"]
        out.append({
            "mesh": p["name"], "level": p["level"], "error": err, "error_source": source, "openvdb_bytes": vdb,
            "report_pick": f"{stored_pick['kind']} L{stored_pick['max_level']} e={stored_pick['relative_error']:g}",
            "grid_bytes": ta.gpu_bytes(stored_pick), "brick_bytes": brick(stored_pick),
            "cheapest_brick": f"{gpu_pick['kind']} L{gpu_pick['max_level']} e={gpu_pick['relative_error']:g}",
            "cheapest_brick_bytes": brick(gpu_pick),
            # What the add-on stores for the report's pick: pack()'s auto, brick unless grid is smaller.
            "default_layout": "brick" if brick(stored_pick) <= ta.gpu_bytes(stored_pick) else "grid",
            "default_bytes": min(brick(stored_pick), ta.gpu_bytes(stored_pick)),
        })
    return out


def blend_sizes(plan: Plan) -> list[dict]:
    # The .blend files (hundreds of MiB) go to a temporary folder, never next to the committed report.
    folder = tempfile.mkdtemp(prefix="gpu-memory-blend-")
    args = [sys.executable, "-m", "benchmarks.gpu_memory.blend_size", "--out", folder,
            "--suzannes", str(plan.blend["suzannes"]), "--spheres", str(plan.blend["spheres"]),
            "--level", str(plan.blend["level"])]
    proc = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=1800)
    shutil.rmtree(folder, ignore_errors=True)
    if proc.returncode != 0:
        raise RuntimeError(f"blend_size failed: {proc.stderr.strip().splitlines()[-3:]}")
    # bpy logs to stdout too (file reads, quit messages): the result is the line holding the JSON list.
    return json.loads(next(line for line in reversed(proc.stdout.splitlines()) if line.startswith("[{")))


def run(plan: Plan, out: Path, quick: bool) -> dict:
    from adf_addon.gl.context import describe, get_context

    t0 = time.time()
    data = {
        "generated": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "quick": quick,
        "command": "python -m benchmarks.gpu_memory" + (" --quick" if quick else ""),
        "git": provenance.git_revision(), "machine": {**provenance.machine(), "gl": describe(get_context())},
        "load_average_at_start": list(os.getloadavg()), "plan": vars(plan),
        "versions": provenance.versions(("numpy", "moderngl")), "platform": platform.platform(),
    }
    data["meshes"] = []
    for name, spec in plan.meshes.items():
        print(f"gpu_memory: {name} L{plan.level}", file=sys.stderr)
        data["meshes"].append(measure_mesh(name, spec, plan))
    tradeoff = DOCS / "tradeoff.json"
    data["peers"] = peer_rows(tradeoff) if tradeoff.is_file() else []
    print("gpu_memory: .blend sizes", file=sys.stderr)
    data["blend"] = blend_sizes(plan)
    data["load_average_at_end"] = list(os.getloadavg())
    data["wall_seconds"] = time.time() - t0
    return data


def main(argv=None) -> None:
    from .report import write_report

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one small ADF, tiny frames, a 2-object .blend")
    ap.add_argument("--out", default=None, help="output folder (default: docs/benchmarks; a temp folder with --quick)")
    ap.add_argument("--report-only", action="store_true", help="rewrite the markdown from the committed JSON")
    args = ap.parse_args(argv)
    out = Path(args.out) if args.out else (Path(tempfile.mkdtemp(prefix="gpu-memory-")) if args.quick else DOCS)
    out.mkdir(parents=True, exist_ok=True)
    if args.report_only:
        data = json.loads((out / "gpu-memory.json").read_text())
    else:
        data = run(QUICK if args.quick else Plan(), out, args.quick)
        (out / "gpu-memory.json").write_text(json.dumps(data, indent=1))
    normals = out / "gpu-memory-normals.json"  # benchmarks.gpu_memory.normals, run apart
    extra = json.loads(normals.read_text()) if normals.is_file() else None
    (out / "gpu-memory.md").write_text(write_report(data, extra))
    print(f"wrote {out / 'gpu-memory.md'}")
