"""One measured configuration of the trade-off benchmark, in a fresh process: prints one JSON row.

    python -m benchmarks.tradeoff.run_one adf MESH KIND LEVEL ERROR [--points N] [--pixels P]
    python -m benchmarks.tradeoff.run_one dense MESH LEVEL [--points N] [--pixels P]

``adf``: build an ADF, then measure it — build seconds per phase, peak memory
of the build, stored bytes per array, GPU bytes per texture (``grid`` layout
with smooth normals, the recommended one, and the seed's ``hash``), errors at
fresh random points (box and band), image metrics and trace cost from three
views (``benchmarks.tradeoff.images``).

``dense``: the dense-grid peer at the same finest resolution (exact distance
at all (2^L + 1)^3 points, ``benchmarks.tradeoff.dense``), measured the same way.

A fresh process per configuration makes the peak memory the build's own: it
is the process's peak RSS (``ru_maxrss``) right after the build minus its RSS
once the mesh and the distance trees were loaded.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time

from ..common.memory import rss_mb


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _load(spec: str):
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import SignedDistance

    mesh = load_mesh(spec)
    return mesh, SignedDistance(mesh)


def on_surface_error(sample, distance, n: int, seed: int = 1) -> dict:
    """|reconstruction - exact| at ``n`` random points *on* the mesh (area-weighted; exact d ~ 0 there).

    Unlike the band of two finest cells, this does not depend on the max
    level: it is the error of the zero level itself, comparable across levels.
    """
    import numpy as np

    from adf_addon.core.stats import band_points

    pts = band_points(distance, 0.0, n, np.random.default_rng(seed))
    e = np.abs(sample(pts) - distance.signed(pts))
    return {"points": int(n), "max": float(e.max()), "rms": float(np.sqrt(np.mean(e * e))),
            "p99": float(np.percentile(e, 99))}


def _mesh_facts(mesh) -> dict:
    lo, hi = mesh.bounds
    return {"faces": int(len(mesh.faces)), "extent": float((hi - lo).max()), "area": float(mesh.area)}


#: Smooth normals are packed (and measured) only up to this many leaves: their
#: packing costs about 20 us per leaf here, more than the build of a big ADF.
SMOOTH_MAX_LEAVES = 150_000


def run_adf(spec: str, kind: str, level: int, error: float, points: int, pixels: int) -> dict:
    """Build and measure one ADF; see the module docstring."""
    from adf_addon import gpu
    from adf_addon.core import BuildParams, build, gradient, sample
    from adf_addon.core.stats import measure_error, summary
    from adf_addon.gl.renderer import TraceRenderer

    from . import images

    mesh, distance = _load(spec)
    base = rss_mb()
    t0 = time.perf_counter()
    adf = build(mesh, BuildParams(kind=kind, max_level=level, error=error), distance=distance)
    wall = time.perf_counter() - t0
    peak = _peak_mb() - base

    t0 = time.perf_counter()
    adf.info["error"] = measure_error(adf, distance, n_points=points)
    adf.info["error"]["surface"] = on_surface_error(lambda p: sample(adf, p), distance, points)
    error_seconds = time.perf_counter() - t0
    row = summary(adf)
    row.pop("params", None)
    row.update(mesh=spec, **_mesh_facts(mesh), build_wall_seconds=wall, peak_build_mb=peak,
               error_seconds=error_seconds, error_param=error,
               max_leaf_error_estimate=adf.info.get("max_leaf_error_estimate"))

    smooth = adf.leaf_count <= SMOOTH_MAX_LEAVES
    t0 = time.perf_counter()
    grid_pack = gpu.pack(adf, normals=smooth, layout="grid")
    pack_seconds = time.perf_counter() - t0
    hash_pack = gpu.pack(adf, normals=False, layout="hash")
    row["gpu"] = {
        "grid": {"bytes": grid_pack.bytes, "logical_bytes": grid_pack.logical_bytes, "seconds": pack_seconds},
        "hash": {"bytes": hash_pack.bytes, "logical_bytes": hash_pack.logical_bytes},
    }

    t0 = time.perf_counter()
    cams = images.cameras(mesh)
    ref = images.Reference(mesh, adf.origin, adf.size, cams, pixels)
    renderer = TraceRenderer(adf, pack=grid_pack)
    seed = TraceRenderer(adf, pack=hash_pack)
    try:
        normal_fns = {"gradient": lambda p: gradient(adf, p)}
        if smooth:
            normal_fns["smooth"] = lambda p: gpu.smooth_normal(adf, grid_pack, p)
        row["render"] = images.measure(adf, renderer, ref, cams, pixels, normal_fns, {"hash": seed})
    finally:
        renderer.release()
        seed.release()
    row["render"].update(pixels=pixels, layout="grid", smooth_normals=smooth, seconds=time.perf_counter() - t0,
                         gl=images.gl_description())
    return row


def run_dense(spec: str, level: int, points: int, pixels: int) -> dict:
    """Compute and measure the dense-grid peer of level ``level``."""
    from adf_addon.core.build import cubic_domain
    from adf_addon.core.tolerance import tol
    from adf_addon.gl.renderer import TraceRenderer

    from . import dense, images

    mesh, distance = _load(spec)
    origin, size = cubic_domain(mesh, tol.domain_padding)
    base = rss_mb()
    t0 = time.perf_counter()
    grid = dense.compute(distance, origin, size, level)
    wall = time.perf_counter() - t0
    peak = _peak_mb() - base
    n = (1 << level) + 1
    row = {"kind": "dense", "max_level": level, "mesh": spec, **_mesh_facts(mesh), "samples": n**3,
           "bytes_total": grid.nbytes, "build_wall_seconds": wall, "peak_build_mb": peak,
           "queries_per_second": n**3 / grid.seconds if grid.seconds > 0 else None,
           "domain": {"origin": grid.origin.tolist(), "size": grid.size, "finest_cell": grid.finest_cell}}
    row["error"] = dense.measure_error(grid, distance, points)
    row["error"]["surface"] = on_surface_error(grid.sample, distance, points)

    t0 = time.perf_counter()
    cams = images.cameras(mesh)
    ref = images.Reference(mesh, origin, size, cams, pixels)
    pack = grid.gpu_pack()
    renderer = TraceRenderer(grid, pack=pack, search_path=dense.shader_search_path())
    try:
        row["render"] = images.measure(grid, renderer, ref, cams, pixels, {"gradient": grid.gradient})
    finally:
        renderer.release()
    row["gpu"] = {"dense": {"bytes": pack.bytes}}
    row["render"].update(pixels=pixels, layout="dense", seconds=time.perf_counter() - t0, gl=images.gl_description())
    return row


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    a = sub.add_parser("adf")
    a.add_argument("mesh")
    a.add_argument("kind")
    a.add_argument("level", type=int)
    a.add_argument("error", type=float)
    d = sub.add_parser("dense")
    d.add_argument("mesh")
    d.add_argument("level", type=int)
    for p in (a, d):
        p.add_argument("--points", type=int, default=20_000, help="fresh random points for the errors")
        p.add_argument("--pixels", type=int, default=256, help="image side in pixels")
    args = ap.parse_args(argv)
    if args.what == "adf":
        row = run_adf(args.mesh, args.kind, args.level, args.error, args.points, args.pixels)
    else:
        row = run_dense(args.mesh, args.level, args.points, args.pixels)
    print(json.dumps(row))


if __name__ == "__main__":
    main(sys.argv[1:])
