"""Scene benchmark: ADFs planned for a camera (``planning.view``) against every object at the nearest one's level.

The scene (``scene.py``): five Suzannes (``../shared/meshes/suzanne.obj``,
each its own object and ADF) at 3, 6, 12, 24 and 48 units along the camera
axis — spread across the image so none hides another — one behind the
camera and one outside the frustum; camera FOV 40 degrees, 960 x 540.

Three builds of it, all boundary ADFs built by ``core.build`` with explicit
settings and packed by ``adf_addon.gpu.pack`` in the layout Build ADF stores
by default (``blender.settings.DEFAULT_GPU_LAYOUT``), and, for comparison, in
the ``hash`` and ``brick`` layouts and the ``grid`` layout with its index
level fitted to each ADF:

* ``view``: :func:`planning.view.plan_view` at 1 px;
* ``nearest``: every visible object with the nearest one's settings (the
  "one level for the whole scene" baseline the issue compares with);
* ``budget``: the view plan under a GPU budget of half the unconstrained
  plan's predicted bytes.

Reported: GPU bytes (measured from each pack's ``bytes``; predicted by the
trade-off model, which predicts the ``grid`` layout), build seconds, each
object's level and near-surface error on screen (its measured band max
error times the planner's pixels per local unit), and camera images traced
by ``adf_addon.gl`` compared with each other and with the exact meshes
rasterised by the same camera (silhouette IoU; depth error: the distance
between the hit points of a pixel, in pixels on screen).

    .venv/bin/python -m benchmarks.scene            # docs/benchmarks/scene.md (+ json, pictures)
    .venv/bin/python -m benchmarks.scene --quick    # smaller Suzannes, smaller image, into --out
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

from adf_addon.blender.settings import DEFAULT_GPU_LAYOUT

from ..common import provenance
from . import scene as sc

OUT = provenance.ROOT / "docs" / "benchmarks"
#: Suzanne's scale: her nearest copy then spans ~30% of the image width and needs level 10 at 1 px.
#: (At scale 1 she would overfill the frame at 3 units and need level 12, beyond any budget here.)
SCALE = 0.2
QUICK_SCALE = 0.05
QUICK_SIZE = (480, 270)
MAX_LEVEL = 11
PIXEL_ERROR = 1.0
ERROR_POINTS = 50_000
#: The layout Build ADF stores by default (the preferences' GPU Layout): what the overlay uploads.
STORED_LAYOUT = DEFAULT_GPU_LAYOUT


def _build(mesh, params, distance):
    from adf_addon.core import build
    from adf_addon.core.stats import measure_error
    from adf_addon.gpu import pack

    t0 = time.perf_counter()
    adf = build(mesh, params, distance=distance)
    seconds = time.perf_counter() - t0
    stored = pack(adf, layout=STORED_LAYOUT)
    hashed = pack(adf, layout="hash")
    brick = pack(adf, layout="brick")
    # The grid layout with its index level chosen per ADF (pack's grid_level), the smallest pack.
    fitted = min(int(pack(adf, layout="grid", grid_level=g).bytes["total"])
                 for g in range(min(2, adf.max_level), min(adf.max_level, 6) + 1))
    band = measure_error(adf, distance, n_points=ERROR_POINTS)["band"]["max"]
    return {"adf": adf, "pack": stored, "seconds": seconds, "band_max": band,
            "gpu_bytes": int(stored.bytes["total"]), "gpu_bytes_hash": int(hashed.bytes["total"]),
            "gpu_bytes_brick": int(brick.bytes["total"]),
            "gpu_bytes_grid_fitted": fitted,
            "level": int(adf.leaf_level.max()), "max_level": adf.max_level, "leaves": adf.leaf_count}


def _row(name, a, b) -> dict:
    """One object's facts: the plan's (``a``: PlannedADF) and the build's (``b``)."""
    return {"name": name, "max_level": a.level, "level_reached": b["level"], "threshold": a.threshold,
            "target_error": a.target_error, "px_per_local": a.px_per_local, "screen_area": a.screen_area,
            "relaxed": a.relaxed, "predicted_gpu_bytes": a.predicted_gpu_bytes, "gpu_bytes": b["gpu_bytes"],
            "gpu_bytes_hash": b["gpu_bytes_hash"], "gpu_bytes_brick": b["gpu_bytes_brick"],
            "gpu_bytes_grid_fitted": b["gpu_bytes_grid_fitted"],
            "predicted_pixel_error": a.predicted_pixel_error,
            "measured_pixel_error": a.pixel_error_of(b["band_max"]), "band_max": b["band_max"],
            "build_seconds": b["seconds"], "leaves": b["leaves"]}


def run(quick: bool, out: Path) -> dict:
    from adf_addon.core import SignedDistance
    from adf_addon.planning.view import plan_view

    size = QUICK_SIZE if quick else sc.SIZE
    scale = QUICK_SCALE if quick else SCALE
    mesh = sc.suzanne()
    cam = sc.camera(size)
    objects = sc.objects(mesh, scale, size)
    world = {o.name: o.world for o in objects}
    distance = SignedDistance(mesh)  # one oracle for every build: they all share Suzanne's geometry
    load = {"before": os.getloadavg()}

    probes: dict = {}
    t0 = time.perf_counter()
    view = plan_view(objects, cam, PIXEL_ERROR, kind="boundary", max_level=MAX_LEVEL, probes=probes)
    plan_seconds = time.perf_counter() - t0
    print(f"plan: {plan_seconds:.2f} s, levels {[a.level for a in view.adfs.values()]}", flush=True)
    built = {k: _build(mesh, a.params, distance) for k, a in view.adfs.items()}
    names = list(view.adfs)
    nearest = view.adfs[names[0]]
    one_level = {k: _build(mesh, nearest.params, distance) for k in names}
    print("built view + nearest", flush=True)

    t0 = time.perf_counter()
    budget_mb = view.predicted_gpu_bytes / 2 / 2**20
    tight = plan_view(objects, cam, PIXEL_ERROR, kind="boundary", max_level=MAX_LEVEL, probes=probes,
                      gpu_budget_mb=budget_mb)
    tight_plan_seconds = time.perf_counter() - t0
    cache = {view.adfs[k].params: b for k, b in built.items()}  # one build per distinct settings

    def build_cached(params):
        if params not in cache:
            cache[params] = _build(mesh, params, distance)
        return cache[params]

    tight_built = {k: build_cached(a.params) for k, a in tight.adfs.items()}
    # The literal layout: all five exactly on the camera axis (the nearest hides the others; the
    # planner does not consider occlusion, so it plans them all the same).
    axis = plan_view(sc.objects(mesh, scale, size, on_axis=True), cam, PIXEL_ERROR, kind="boundary",
                     max_level=MAX_LEVEL, probes=probes)
    axis_built = {k: build_cached(a.params) for k, a in axis.adfs.items()}
    axis_nearest = build_cached(axis.adfs[names[0]].params)
    load["after_builds"] = os.getloadavg()

    images = {
        "mesh": sc.render_meshes([(mesh, world[k]) for k in names], cam, size),
        "view": sc.render_adfs([(b["adf"], b["pack"], world[k]) for k, b in built.items()], cam, size),
        "nearest": sc.render_adfs([(b["adf"], b["pack"], world[k]) for k, b in one_level.items()], cam, size),
        "budget": sc.render_adfs([(b["adf"], b["pack"], world[k]) for k, b in tight_built.items()], cam, size),
    }
    comparisons = {
        "view_vs_nearest": sc.compare(images["view"], images["nearest"], cam),
        "view_vs_mesh": sc.compare(images["view"], images["mesh"], cam),
        "nearest_vs_mesh": sc.compare(images["nearest"], images["mesh"], cam),
        "budget_vs_nearest": sc.compare(images["budget"], images["nearest"], cam),
    }
    tag = "-quick" if quick else ""
    pictures = _pictures(images, out, tag)

    def total(rows, key):
        return sum(r[key] for r in rows)

    view_rows = [_row(k, view.adfs[k], built[k]) for k in names]
    tight_rows = [_row(k, tight.adfs[k], tight_built[k]) for k in names]
    data = {
        "quick": quick, "stored_layout": STORED_LAYOUT,
        "size": list(size), "scale": scale, "pixel_error": PIXEL_ERROR, "max_level": MAX_LEVEL,
        "fov_deg": sc.FOV_DEG, "distances": list(sc.DISTANCES),
        "skipped": {p.name: p.reason for p in view.skipped},
        "view": {"rows": view_rows, "plan_seconds": plan_seconds, "probe_seconds": view.probe_seconds,
                 "gpu_bytes": total(view_rows, "gpu_bytes"), "gpu_bytes_hash": total(view_rows, "gpu_bytes_hash"),
                 "gpu_bytes_brick": total(view_rows, "gpu_bytes_brick"),
                 "gpu_bytes_grid_fitted": total(view_rows, "gpu_bytes_grid_fitted"),
                 "predicted_gpu_bytes": view.predicted_gpu_bytes,
                 "build_seconds": total(view_rows, "build_seconds")},
        "nearest": {"max_level": nearest.level, "threshold": nearest.threshold,
                    "gpu_bytes": sum(b["gpu_bytes"] for b in one_level.values()),
                    "gpu_bytes_hash": sum(b["gpu_bytes_hash"] for b in one_level.values()),
                    "gpu_bytes_brick": sum(b["gpu_bytes_brick"] for b in one_level.values()),
                    "gpu_bytes_grid_fitted": sum(b["gpu_bytes_grid_fitted"] for b in one_level.values()),
                    "predicted_gpu_bytes": len(names) * nearest.predicted_gpu_bytes,
                    "build_seconds": sum(b["seconds"] for b in one_level.values()),
                    "build_seconds_each": [b["seconds"] for b in one_level.values()],
                    "measured_pixel_error": [view.adfs[k].pixel_error_of(one_level[k]["band_max"]) for k in names]},
        "budget": {"budget_bytes": tight.gpu_budget_bytes, "fits": tight.fits, "rows": tight_rows,
                   "predicted_gpu_bytes": tight.predicted_gpu_bytes, "plan_seconds": tight_plan_seconds,
                   "gpu_bytes": total(tight_rows, "gpu_bytes"),
                   "relaxed": {a.key: a.predicted_pixel_error for a in tight.relaxed}},
        "on_axis": {"rows": [_row(k, axis.adfs[k], axis_built[k]) for k in axis.adfs],
                    "skipped": {p.name: p.reason for p in axis.skipped},
                    "gpu_bytes": sum(b["gpu_bytes"] for b in axis_built.values()),
                    "nearest_gpu_bytes": len(axis.adfs) * axis_nearest["gpu_bytes"],
                    "same_settings_as_spread": all(axis.adfs[k].params == view.adfs[k].params for k in names)},
        "images": comparisons,
        "pictures": pictures,
        "load": load,
        "versions": provenance.versions(),
        "git": provenance.git_revision(),
        "machine": provenance.machine(),
    }
    for key in ("gpu_bytes", "gpu_bytes_hash", "gpu_bytes_brick", "gpu_bytes_grid_fitted"):
        data["view"][key.replace("gpu_bytes", "gpu_fraction_of_nearest")] = data["view"][key] / data["nearest"][key]
    data["view"]["build_seconds_ratio"] = data["view"]["build_seconds"] / data["nearest"]["build_seconds"]
    data["median_build_seconds_nearest"] = statistics.median(data["nearest"]["build_seconds_each"])
    return data


def _pictures(images, out: Path, tag: str) -> dict:
    from adf_addon.shading.png import write_png

    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for name, img in images.items():
        path = out / f"scene{tag}-{name}.png"
        rgba = img.color.copy()
        rgba[~img.mask] = (255, 255, 255, 255)  # white background for the report
        write_png(str(path), rgba)
        files[name] = path.name
    # Where the two ADF images differ: red = only the view plan hits, blue = only the one-level scene.
    a, b = images["view"].mask, images["nearest"].mask
    diff = np.full(a.shape + (4,), 255, np.uint8)
    diff[a & b] = (200, 200, 200, 255)
    diff[a & ~b] = (220, 30, 30, 255)
    diff[b & ~a] = (30, 60, 220, 255)
    path = out / f"scene{tag}-difference.png"
    write_png(str(path), diff)
    files["difference"] = path.name
    return files


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.scene", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small Suzannes and image (a smoke test, ~1 min)")
    ap.add_argument("--out", type=Path, default=OUT, help="output folder (default docs/benchmarks)")
    ap.add_argument("--report-only", action="store_true", help="rewrite the report from the committed JSON")
    args = ap.parse_args(argv)
    from .report import write_report

    tag = "-quick" if args.quick else ""
    json_path = args.out / f"scene{tag}.json"
    if args.report_only:
        data = json.loads(json_path.read_text())
    else:
        data = run(args.quick, args.out)
        args.out.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(data, indent=1, default=float))
    (args.out / f"scene{tag}.md").write_text(write_report(data))
    print(f"wrote {json_path} and scene{tag}.md", file=sys.stderr)
