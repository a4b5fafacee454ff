"""One mesh at one level in a fresh process, for the render benchmark: prints one JSON document.

    python -m benchmarks.render.run_one MESH NAME LEVEL ERROR [--kinds global,boundary,surface]
        [--pixels 512] [--views front,top,iso] [--rounds 7] [--dense-cap-s 200]
        [--pictures DIR --picture-pixels 384 --picture-kind surface] [--oblique --oblique-pixels 512]

Builds the ADF of every kind, packs each in the ``hash`` (seed), ``grid`` and
``brick`` (shared 16-bit samples, the add-on's stored default) layouts,
computes the dense-grid peer of the same finest resolution (exact distance
at every lattice point, ``benchmarks.tradeoff.dense``; when its predicted
query time exceeds ``--dense-cap-s``, the global ADF resampled at
those points instead) and traces all of them
round-robin under the same cameras (``benchmarks.render.measure``), so the
frame-time ratios between layouts, kinds and the dense grid are measured
under the same machine load. The surface ADF is also traced by the sphere
march the project used before issue 15 (``SPHERE``, same pack): its steps,
frame times and images against the project's leaf-aware tracer.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

KINDS = ("global", "boundary", "surface")
LAYOUTS = ("hash", "grid", "brick")
#: Label of the sphere march the project traced with before issue 15 (surface ADF, grid layout).
SPHERE = "surface/grid/sphere"
DENSE_SPHERE = "dense/sphere"
#: A dense level whose grid exceeds this many bytes is not computed (L = 9 is 0.5 GiB).
DENSE_MAX_BYTES = 1 << 29


def _dense(mesh, distance, level: int, cap_s: float, fallback_adf=None) -> tuple[object | None, dict]:
    """The dense-grid peer, or None with the reason it was skipped.

    Exact distance at every lattice point when the calibrated query time fits
    ``cap_s``; otherwise, if ``fallback_adf`` (the global ADF, error below its
    threshold everywhere) is given, its reconstruction at the lattice points:
    the texture, its bytes and its lookup cost are the same, and the march
    differs from the exact grid's only by that error.
    """
    from adf_addon.core.build import cubic_domain
    from adf_addon.core.tolerance import tol

    from ..tradeoff import dense

    origin, size = cubic_domain(mesh, tol.domain_padding)
    n = (1 << level) + 1
    if 4 * n**3 > DENSE_MAX_BYTES:
        return None, {"skipped": f"{4 * n**3} bytes > {DENSE_MAX_BYTES}"}
    # Calibrate the exact-query rate on this mesh before committing to n^3 queries.
    probe = origin + np.random.default_rng(0).random((20_000, 3)) * size
    t0 = time.perf_counter()
    distance.signed(probe)
    rate = len(probe) / (time.perf_counter() - t0)
    predicted = n**3 / rate
    if predicted <= cap_s:
        grid = dense.compute(distance, origin, size, level)
        return grid, {"source": "exact", "seconds": grid.seconds, "samples": n**3, "bytes": grid.nbytes,
                      "queries_per_second": n**3 / grid.seconds if grid.seconds > 0 else None}
    reason = f"exact queries predicted {predicted:.0f} s > cap {cap_s:.0f} s"
    if fallback_adf is None:
        return None, {"skipped": reason, "queries_per_second": rate}
    grid = _resample(fallback_adf, level)
    return grid, {"source": f"resampled from the global ADF ({reason})", "seconds": grid.seconds,
                  "samples": n**3, "bytes": grid.nbytes, "queries_per_second": rate}


def _resample(adf, level: int, chunk: int = 1 << 20):
    """A ``DenseGrid`` of ``adf``'s reconstruction at its (2^level + 1)^3 lattice points ([z, y, x] order)."""
    from adf_addon.core import sample

    from ..tradeoff.dense import DenseGrid

    n = (1 << level) + 1
    step = adf.size / (1 << level)
    values = np.empty(n**3, dtype=np.float32)
    t0 = time.perf_counter()
    for start in range(0, n**3, chunk):
        idx = np.arange(start, min(start + chunk, n**3))
        pts = adf.origin + step * np.stack([idx % n, (idx // n) % n, idx // (n * n)], axis=1)
        values[idx] = sample(adf, pts)
    return DenseGrid(adf.origin, adf.size, level, values.reshape(n, n, n), time.perf_counter() - t0)


def _build(mesh, distance, kind: str, level: int, error: float):
    from adf_addon.core import BuildParams, build

    t0 = time.perf_counter()
    adf = build(mesh, BuildParams(kind=kind, max_level=level, error=error), distance=distance)
    row = {"kind": kind, "build_seconds": time.perf_counter() - t0, "leaves": adf.leaf_count,
           "samples": adf.sample_count, "bytes_total": adf.bytes_stored()["total"],
           "leaves_per_level": adf.leaves_per_level(), "level_reached": int(adf.leaf_level.max())}
    return adf, row


def _against_sphere(leaf, sphere, adf, cams: dict, size) -> dict:
    """view -> the project's tracer against the sphere march: images (cap 64 and cap 1024) and iterations."""
    from adf_addon.shading.trace_settings import TraceSettings

    from . import measure as rm

    eps = TraceSettings().eps_mesh(adf)
    out = {}
    for view, camera in cams.items():
        img = leaf.render(camera, size, TraceSettings())
        ref64 = sphere.render(camera, size, TraceSettings())
        ref1024 = sphere.render(camera, size, TraceSettings(max_iter=1024))
        out[view] = {"cap64": rm.compare_images(img, ref64, adf, eps),
                     "cap1024": rm.compare_images(img, ref1024, adf, eps),
                     "sphere_cap1024": rm.frame_stats(ref1024)}
    return out


def _oblique(leaf, sphere, adf, mesh, pixels: int) -> dict:
    """Issue 15's bunny figure: the oblique camera, both tracers at cap 64, silhouettes against the mesh.

    The leaf tracer also runs with plain steps (``leaf_plain``) and, on top of that, from the padded cube
    instead of the pack's sublevel box (``leaf_cube``: the tracer as it was before either), so the report
    shows what each of the two takes off.
    """
    import dataclasses

    from adf_addon.gl.mesh_raster import MeshRasterizer
    from adf_addon.gl.metrics import iou
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.shading.trace_settings import TraceSettings

    from . import measure as rm

    camera = rm.oblique_camera(*mesh.bounds)
    size = (pixels, pixels)
    raster = MeshRasterizer(mesh.vertices, mesh.faces, adf.origin, adf.size)
    try:
        ref = raster.render(camera, size)
    finally:
        raster.release()
    eps = TraceSettings().eps_mesh(adf)
    out = {"pixels": pixels, "mesh_pixels": int(ref.mask.sum())}
    images = {}
    cube = TraceRenderer(adf, pack=dataclasses.replace(leaf.pack, trace_bounds=[]))
    try:
        for label, renderer, settings in (
            ("leaf", leaf, TraceSettings()), ("leaf_plain", leaf, TraceSettings(relax=False)),
            ("leaf_cube", cube, TraceSettings(relax=False)), ("sphere", sphere, TraceSettings()),
            ("sphere_cap1024", sphere, TraceSettings(max_iter=1024)),
        ):
            img = renderer.render(camera, size, settings)
            images[label] = img
            out[label] = {**rm.frame_stats(img), "max_iter": settings.max_iter,
                          "silhouette_iou_mesh": iou(img.hit_mask, ref.mask)}
    finally:
        cube.release()
    out["leaf_vs_sphere"] = rm.compare_images(images["leaf"], images["sphere"], adf, eps)
    out["leaf_vs_sphere_cap1024"] = rm.compare_images(images["leaf"], images["sphere_cap1024"], adf, eps)
    out["leaf_vs_leaf_cube"] = rm.compare_images(images["leaf"], images["leaf_cube"], adf, eps)
    return out


def run(args) -> dict:
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import SignedDistance
    from adf_addon.gl.context import describe
    from adf_addon.gl.renderer import TraceRenderer

    from ..tradeoff import dense as dense_mod
    from . import measure as rm
    from . import tracers

    t_start = time.perf_counter()
    mesh = load_mesh(args.mesh)
    distance = SignedDistance(mesh)
    doc = {"name": args.name, "mesh": args.mesh, "max_level": args.level, "error_param": args.error,
           "faces": int(len(mesh.faces)), "pixels": args.pixels, "views": args.views, "rounds": args.rounds}
    adfs, doc["adfs"] = {}, {}
    for kind in args.kinds:
        adfs[kind], doc["adfs"][kind] = _build(mesh, distance, kind, args.level, args.error)
    grid, doc["dense"] = _dense(mesh, distance, args.level, args.dense_cap_s, adfs.get("global"))

    renderers, packs = {}, {}
    try:
        for kind, adf in adfs.items():
            for layout in LAYOUTS:
                r = TraceRenderer(adf, layout=layout)
                renderers[f"{kind}/{layout}"] = r
                packs[f"{kind}/{layout}"] = {"bytes": int(r.pack.bytes["total"]),
                                             "bytes_per_leaf": float(r.pack.stats["bytes_per_leaf"])}
        if "surface" in adfs:
            # The sphere march the project traced with before issue 15, on the same pack: steps, frames, images.
            renderers[SPHERE] = TraceRenderer(adfs["surface"], pack=renderers["surface/grid"].pack,
                                              search_path=tracers.search_path("sphere"))
            packs[SPHERE] = dict(packs["surface/grid"])
        if grid is not None:
            if not np.allclose(grid.origin, next(iter(adfs.values())).origin):
                raise RuntimeError("dense grid and ADF domains differ")
            renderers["dense"] = TraceRenderer(grid, pack=grid.gpu_pack(), search_path=dense_mod.shader_search_path())
            packs["dense"] = {"bytes": int(grid.nbytes)}
            # The dense grid traced by the sphere march too: the leaf-aware march gains little on a grid whose
            # every leaf is a finest cell, so the ADF is also compared with the faster of the two.
            renderers[DENSE_SPHERE] = TraceRenderer(grid, pack=renderers["dense"].pack, search_path=[
                tracers.search_path("sphere")[0], *dense_mod.shader_search_path()])
            packs[DENSE_SPHERE] = dict(packs["dense"])
        cams = rm.cameras(mesh, args.views)
        doc["fields"] = rm.measure(renderers, cams, (args.pixels, args.pixels), args.rounds)
        for label, entry in doc["fields"].items():
            entry.update(packs[label])
        if SPHERE in renderers:
            doc["tracer_vs_sphere"] = _against_sphere(renderers["surface/grid"], renderers[SPHERE], adfs["surface"],
                                                      cams, (args.pixels, args.pixels))
        if args.oblique and SPHERE in renderers:
            doc["oblique"] = _oblique(renderers["surface/grid"], renderers[SPHERE], adfs["surface"], mesh,
                                      args.oblique_pixels)
        doc["gl"] = describe(next(iter(renderers.values())).ctx)
    finally:
        for r in renderers.values():
            r.release()
    if args.pictures and args.picture_kind in adfs:
        from . import pictures as render_pictures

        cam = rm.cameras(mesh, ("iso",))["iso"]
        doc["pictures"] = render_pictures.write_pictures(adfs[args.picture_kind], cam, args.name, args.pictures,
                                                         args.picture_pixels)
        doc["picture_kind"] = args.picture_kind
    doc["wall_seconds"] = time.perf_counter() - t_start
    return doc


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mesh", help="mesh file or demo:NAME")
    ap.add_argument("name")
    ap.add_argument("level", type=int)
    ap.add_argument("error", type=float, help="subdivision threshold, mesh units")
    ap.add_argument("--kinds", type=lambda s: s.split(","), default=list(KINDS))
    ap.add_argument("--pixels", type=int, default=512)
    ap.add_argument("--views", type=lambda s: s.split(","), default=["front", "top", "iso"])
    ap.add_argument("--rounds", type=int, default=7, help="timed draws per field and view")
    ap.add_argument("--dense-cap-s", type=float, default=200.0,
                    help="above this predicted exact-query time, resample the global ADF for the dense grid")
    ap.add_argument("--pictures", default=None, help="folder for the pictures of every view")
    ap.add_argument("--picture-pixels", type=int, default=384)
    ap.add_argument("--picture-kind", default="surface")
    ap.add_argument("--oblique", action="store_true", help="also measure issue 15's oblique camera (surface ADF)")
    ap.add_argument("--oblique-pixels", type=int, default=512)
    print(json.dumps(run(ap.parse_args(argv))))


if __name__ == "__main__":
    main(sys.argv[1:])
