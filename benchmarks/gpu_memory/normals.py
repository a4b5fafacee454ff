"""Smooth normals per layout: frame time and angle error of ``rgb8`` (grid) against ``oct16`` (brick).

    python -m benchmarks.gpu_memory.normals [--quick] [--out DIR]

Writes ``gpu-memory-normals.json`` next to the GPU memory report (``--out``,
default ``docs/benchmarks``), which :mod:`.report` adds as a section. One
level-8 surface bunny (``--quick``: a level-5 torus at 96²): the shaded view
with smooth normals (``--normals smooth``) in the ``grid`` layout with ``rgb8``
normals, the ``brick`` layout with ``oct16`` normals and, as the reference, the
``hash`` layout with ``float`` normals, traced round-robin; the angle between
each layout's normal and the reference's at every pixel both hit, and the
normals' GPU bytes per leaf.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from .benchmark import DOCS, RELATIVE_ERROR, SHARED, _cameras

FIELDS = {
    "grid-rgb8": {"layout": "grid", "normal_format": "rgb8"},
    "brick-oct16": {"layout": "brick"},
    "hash-float": {"layout": "hash", "normal_format": "float"},
}


def run(quick: bool) -> dict:
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import BuildParams, build
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.gpu import pack
    from adf_addon.shading.trace_settings import TraceSettings

    spec, level, pixels, rounds = ("demo:torus", 5, 96, 2) if quick else (str(SHARED / "stanford-bunny.obj"), 8, 512, 5)
    mesh = load_mesh(spec)
    lo, hi = mesh.bounds
    adf = build(mesh, BuildParams(kind="surface", max_level=level, error=RELATIVE_ERROR * float((hi - lo).max())))
    packs = {k: pack(adf, normals=True, **kw) for k, kw in FIELDS.items()}
    plain = {k: pack(adf, **kw).bytes["total"] for k, kw in FIELDS.items()}
    renderers = {k: TraceRenderer(adf, normals="smooth", pack=p) for k, p in packs.items()}
    cams = _cameras(mesh, ("iso", "oblique"))
    settings = TraceSettings(normals="smooth", mode="normals")
    times = {k: {v: [] for v in cams} for k in renderers}
    images = {}
    t0 = time.time()
    try:
        for r in renderers.values():  # warm-up: the first draw of a program compiles and uploads
            r.render(next(iter(cams.values())), (pixels, pixels), settings)
        for _ in range(rounds):
            for v, camera in cams.items():
                for k, r in renderers.items():
                    img = r.render(camera, (pixels, pixels), settings)
                    times[k][v].append(img.gpu_seconds)
                    images[(k, v)] = img
    finally:
        for r in renderers.values():
            r.release()
    out = {"mesh": spec, "level": level, "leaves": adf.leaf_count, "pixels": pixels, "rounds": rounds,
           "load_average": list(os.getloadavg()), "fields": {}}
    for k in renderers:
        views = {}
        for v in cams:
            a, ref = images[(k, v)], images[("hash-float", v)]
            both = a.hit_mask & ref.hit_mask
            na = a.color[..., :3][both].astype(np.float64) / 255.0 * 2 - 1
            nr = ref.color[..., :3][both].astype(np.float64) / 255.0 * 2 - 1
            na /= np.maximum(np.linalg.norm(na, axis=1, keepdims=True), 1e-9)
            nr /= np.maximum(np.linalg.norm(nr, axis=1, keepdims=True), 1e-9)
            angle = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", na, nr), -1, 1)))
            views[v] = {
                "frame_seconds": statistics.median(times[k][v]),
                "ratio_to_grid": statistics.median(
                    [x / y for x, y in zip(times[k][v], times["grid-rgb8"][v], strict=True)]),
                "angle_deg_vs_float": {"mean": float(angle.mean()), "p99": float(np.percentile(angle, 99)),
                                       "max": float(angle.max())} if len(angle) else None,
            }
        out["fields"][k] = {"normal_bytes_per_leaf": (packs[k].bytes["total"] - plain[k]) / adf.leaf_count,
                            "bytes_per_leaf": packs[k].bytes["total"] / adf.leaf_count, "views": views}
    out["wall_seconds"] = time.time() - t0
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    out = Path(args.out) if args.out else DOCS
    out.mkdir(parents=True, exist_ok=True)
    data = run(args.quick)
    (out / "gpu-memory-normals.json").write_text(json.dumps(data, indent=1))
    print(f"wrote {out / 'gpu-memory-normals.json'}", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1:])
