"""Refinement that varies across one object: 12 Suzannes in a row, Build for View with and without a level ceiling.

One mesh (one ADF) of 12 Suzannes (``../shared/meshes/suzanne.obj``, scale 0.2) one unit apart along the
camera's axis, the camera 1.5 units before the first, beside the row so every copy shows, receding; FOV 40
degrees, 320 x 180, 1 px, max level 12, boundary ADFs. Two plans of the same view:

* ``one level``: :func:`planning.view.plan_view` as before: the whole mesh at the level its nearest
  point needs;
* ``varying``: ``plan_view(..., vary=True)``: the same max level, with a level ceiling over the cube
  (:mod:`adf_addon.planning.view_ceiling`): fine near the camera, coarse far away and outside the frustum.

Measured, same run: stored bytes (the ADF's arrays) and GPU bytes (the pack Build ADF stores), leaves and
build seconds; the projected error point by point (:func:`view_ceiling.projected_error`: |ADF - exact| at
50,000 fresh points within two finest cells of the surface, times the camera's pixels per unit there);
silhouette IoU of the traced ADF (``adf_addon.gl``) against the exact mesh rasterised by the same camera.
Then the camera turns (its target 0.6 unit further to the side) and the varying ADF is *refined*
for the new view (:func:`core.rebuild.refine`), against a fresh build for that view: the same ADF, and
the queries and seconds it took.

    .venv/bin/python -m benchmarks.view_row            # docs/benchmarks/view-row.md (+ json, pictures)
    .venv/bin/python -m benchmarks.view_row --quick    # a smaller image and level, into --out
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from adf_addon.blender.settings import DEFAULT_GPU_LAYOUT

from ..common import provenance
from ..common.report_files import write_report
from ..scene import scene as sc

OUT = provenance.ROOT / "docs" / "benchmarks"
COPIES = 12
SCALE = 0.2
SPACING = 1.0
EYE_BEFORE = 1.5
#: The eye beside and above the row, looking past its middle: every copy shows, receding.
EYE_SIDE, EYE_UP, TARGET_SIDE = 0.45, 0.25, -0.3
SIZE = (320, 180)
MAX_LEVEL = 12
QUICK = {"size": (160, 90), "max_level": 9}
PIXEL_ERROR = 1.0
ERROR_POINTS = 50_000
#: The second view: the eye this far along the row, and the target this far to the side.
MOVE, TURN = 0.0, -0.6


def row_mesh(copies: int = COPIES, scale: float = SCALE, spacing: float = SPACING):
    """One mesh of ``copies`` Suzannes along +Y, ``spacing`` apart, the first at the origin."""
    from adf_addon.core.mesh import Mesh

    s = sc.suzanne()
    v = np.concatenate([s.vertices * scale + np.array([0.0, i * spacing, 0.0]) for i in range(copies)])
    f = np.concatenate([s.faces + i * len(s.vertices) for i in range(copies)])
    return Mesh.from_arrays(v, f)


def camera(size, move: float = 0.0, turn: float = 0.0):
    """Before the row, a little above and to the side of it, looking along it."""
    from adf_addon.planning.view import ViewCamera

    eye = (EYE_SIDE, -EYE_BEFORE + move, EYE_UP)
    return ViewCamera.perspective(eye, (TARGET_SIDE + turn, 0.5 * (COPIES - 1) * SPACING, 0.0), fov_deg=40.0,
                                  width=size[0], height=size[1], near=0.05, far=200.0)


def _built(mesh, planned, distance, cam, ceiling=None, keep_source=False) -> dict:
    from adf_addon.core import build
    from adf_addon.gpu import pack
    from adf_addon.planning.view_ceiling import projected_error

    t0 = time.perf_counter()
    adf = build(mesh, planned.params, distance=distance, ceiling=ceiling, keep_source=keep_source)
    seconds = time.perf_counter() - t0
    gpu = pack(adf, layout=DEFAULT_GPU_LAYOUT)
    err = projected_error(adf, distance, cam, [(np.eye(4), 1.0)], n_points=ERROR_POINTS)
    return {"adf": adf, "pack": gpu, "seconds": seconds, "leaves": adf.leaf_count,
            "stored_bytes": int(adf.bytes_stored()["total"]), "gpu_bytes": int(gpu.bytes["total"]),
            "level": int(adf.max_level), "threshold": float(planned.params.error), "projected_error": err,
            "exact_queries": int(adf.info["exact_queries"])}


def run(quick: bool, out: Path) -> dict:
    from adf_addon.core import SignedDistance
    from adf_addon.core.rebuild import refine
    from adf_addon.planning.view import SceneObject, plan_view

    size = QUICK["size"] if quick else SIZE
    max_level = QUICK["max_level"] if quick else MAX_LEVEL
    mesh = row_mesh()
    cam = camera(size)
    objects = [SceneObject("row", mesh, np.eye(4))]
    distance = SignedDistance(mesh)
    load = {"before": os.getloadavg()}
    probes: dict = {}
    t0 = time.perf_counter()
    one = plan_view(objects, cam, PIXEL_ERROR, kind="boundary", max_level=max_level, probes=probes).adfs["row"]
    plan_seconds = time.perf_counter() - t0
    t0 = time.perf_counter()
    var = plan_view(objects, cam, PIXEL_ERROR, kind="boundary", max_level=max_level, probes=probes,
                    vary=True).adfs["row"]
    vary_seconds = time.perf_counter() - t0
    print(f"plans: one level {one.level}, varying {var.ceiling_facts}", flush=True)
    varying = _built(mesh, var, distance, cam, var.ceiling, keep_source=True)
    one_level = _built(mesh, one, distance, cam)
    print(f"built: varying {varying['seconds']:.1f} s, one level {one_level['seconds']:.1f} s", flush=True)

    images = {"varying": sc.render_adfs([(varying["adf"], varying["pack"], np.eye(4))], cam, size),
              "one_level": sc.render_adfs([(one_level["adf"], one_level["pack"], np.eye(4))], cam, size),
              "mesh": sc.render_meshes([(mesh, np.eye(4))], cam, size)}
    compared = {"varying_vs_mesh": sc.compare(images["varying"], images["mesh"], cam),
                "one_level_vs_mesh": sc.compare(images["one_level"], images["mesh"], cam),
                "varying_vs_one_level": sc.compare(images["varying"], images["one_level"], cam)}

    # A new view: refine the varying ADF, against a fresh build for that view.
    cam2 = camera(size, MOVE, TURN)
    var2 = plan_view(objects, cam2, PIXEL_ERROR, kind="boundary", max_level=max_level, probes=probes,
                     vary=True).adfs["row"]
    # The stored ADF's threshold serves the new view when it is within a step below the one it wants.
    kept = var2.accepts_threshold(varying["threshold"])
    if kept:
        var2.params = replace(var2.params, error=varying["threshold"])
    t0 = time.perf_counter()
    refined = refine(varying["adf"], var2.ceiling, distance=distance, error=var2.params.error)
    refine_seconds = time.perf_counter() - t0
    fresh = _built(mesh, var2, distance, cam2, var2.ceiling)
    same = bool(np.array_equal(refined.leaf_level, fresh["adf"].leaf_level)
                and np.array_equal(refined.sample_value, fresh["adf"].sample_value))
    load["after"] = os.getloadavg()

    def facts(b):
        return {k: v for k, v in b.items() if k not in ("adf", "pack")}

    doc = {
        "provenance": {"versions": provenance.versions(), "git": provenance.git_revision(),
                       "machine": provenance.machine(), "load": load},
        "quick": quick, "copies": COPIES, "scale": SCALE, "spacing": SPACING, "eye_before": EYE_BEFORE,
        "size": list(size), "max_level": max_level, "pixel_error": PIXEL_ERROR, "layout": DEFAULT_GPU_LAYOUT,
        "faces": int(len(mesh.faces)),
        "plans": {"one_level": {"level": one.level, "threshold": one.threshold, "px_per_local": one.px_per_local,
                                "predicted_pixel_error": one.predicted_pixel_error, "seconds": plan_seconds},
                  "varying": {"level": var.level, "threshold": var.threshold, "ceiling": var.ceiling_facts,
                              "seconds": vary_seconds}},
        "one_level": facts(one_level), "varying": facts(varying),
        "stored_fraction": varying["stored_bytes"] / one_level["stored_bytes"],
        "gpu_fraction": varying["gpu_bytes"] / one_level["gpu_bytes"],
        "images": compared,
        "refine": {"move": MOVE, "turn": TURN, "ceiling": var2.ceiling_facts, "same_as_fresh_build": same,
                   "threshold_kept": kept, "threshold_range": list(var2.threshold_range),
                   "refine_seconds": refine_seconds, "fresh_seconds": fresh["seconds"],
                   "refine_queries": int(refined.info["rebuild"]["resampled_queries"]),
                   "fresh_queries": fresh["exact_queries"], "incremental": refined.info["rebuild"]["incremental"],
                   "reused_leaves": refined.info["rebuild"].get("reused_leaves", 0),
                   "reason": refined.info["rebuild"]["reason"],
                   "fresh_projected_error": fresh["projected_error"]},
        "pictures": _pictures(images, out, "-quick" if quick else ""),
    }
    return doc


def _pictures(images, out: Path, tag: str) -> dict:
    from adf_addon.shading.png import write_png

    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for name, img in images.items():
        rgba = img.color.copy()
        rgba[~img.mask] = (255, 255, 255, 255)
        path = out / f"view-row{tag}-{name.replace('_', '-')}.png"
        write_png(str(path), rgba)
        files[name] = path.name
    return files


def _mib(n) -> str:
    return f"{n / 2**20:.2f}"


def report(d: dict) -> str:
    v, o, r, im = d["varying"], d["one_level"], d["refine"], d["images"]
    ceiling = d["plans"]["varying"]["ceiling"]
    shares = ", ".join(f"level {k}: {100 * s:.1f} %" for k, s in sorted(ceiling["volume_by_level"].items(),
                                                                        key=lambda kv: int(kv[0])))
    worst = v["projected_error"]["max"]
    iou = im["varying_vs_mesh"]["iou"]
    lines = [
        "# Refinement that varies across one object: 12 Suzannes in a row",
        "",
        "`python -m benchmarks.view_row` (`benchmarks/view_row/`); the JSON beside this file holds every number.",
        "",
        f"One mesh of {d['copies']} Suzannes (`../shared/meshes/suzanne.obj`, scale {d['scale']}, {d['faces']:,}"
        f" triangles) {d['spacing']:g} unit apart along the camera's axis, the eye {d['eye_before']:g} units before"
        f" the first and beside the row, so every copy shows; {d['size'][0]} x {d['size'][1]}, FOV 40 degrees,"
        f" {d['pixel_error']:g} px, max level {d['max_level']}, boundary ADFs. *One level*: `plan_view` as before;"
        " *varying*: `plan_view(..., vary=True)`, the same max level with a level ceiling over the cube"
        " (`planning/view_ceiling.py`).",
        "",
        f"Ceiling of the varying plan ({ceiling['boxes_in_view']:,} of {ceiling['boxes']:,} grid boxes in view):"
        f" {shares} of the cube.",
        "",
        "## The issue's figures",
        "",
        "| figure | bar | measured | met |",
        "|---|---|---|---|",
        f"| stored bytes, varying / one level | <= 40 % | {100 * d['stored_fraction']:.1f} %"
        f" ({_mib(v['stored_bytes'])} / {_mib(o['stored_bytes'])} MiB) | "
        f"{'yes' if d['stored_fraction'] <= 0.4 else 'no'} |",
        f"| worst projected error (point by point, in view) | <= 1 px | {worst:.2f} px |"
        f" {'yes' if worst <= 1.0 else 'no'} |",
        f"| silhouette IoU against the rasterised mesh | >= 0.99 | {iou:.4f} | {'yes' if iou >= 0.99 else 'no'} |",
        f"| a new view refines, not rebuilds | the fresh build's ADF |"
        f" {'identical' if r['same_as_fresh_build'] else 'differs'};"
        f" {r['refine_queries']:,} of {r['fresh_queries']:,} queries, {r['refine_seconds']:.2f} s against"
        f" {r['fresh_seconds']:.2f} s{'' if r['incremental'] else ' (full build: ' + str(r['reason']) + ')'} |"
        f" {'yes' if r['same_as_fresh_build'] and r['incremental'] else 'no'} |",
        "",
        "## Both plans",
        "",
        "| | one level | varying | ratio |",
        "|---|---|---|---|",
        f"| stored MiB | {_mib(o['stored_bytes'])} | {_mib(v['stored_bytes'])} | {d['stored_fraction']:.3f} |",
        f"| GPU MiB (`{d['layout']}` pack) | {_mib(o['gpu_bytes'])} | {_mib(v['gpu_bytes'])} |"
        f" {d['gpu_fraction']:.3f} |",
        f"| leaves | {o['leaves']:,} | {v['leaves']:,} | {v['leaves'] / o['leaves']:.3f} |",
        f"| exact queries | {o['exact_queries']:,} | {v['exact_queries']:,} |"
        f" {v['exact_queries'] / o['exact_queries']:.3f} |",
        f"| build seconds | {o['seconds']:.2f} | {v['seconds']:.2f} | {v['seconds'] / o['seconds']:.3f} |",
        f"| threshold | {d['plans']['one_level']['threshold']:.3g} | {d['plans']['varying']['threshold']:.3g} | |",
        f"| projected error, max / p99 px | {o['projected_error']['max']:.2f} / {o['projected_error']['p99']:.2f} |"
        f" {v['projected_error']['max']:.2f} / {v['projected_error']['p99']:.2f} | |",
        f"| IoU against the mesh | {im['one_level_vs_mesh']['iou']:.4f} | {im['varying_vs_mesh']['iou']:.4f} | |",
        "",
        f"The one-level plan predicts {d['plans']['one_level']['predicted_pixel_error']:.2f} px at its nearest point"
        " (the trade-off model's floor for open meshes, two finest cells, is pessimistic for Suzanne: see"
        " `tradeoff.md`); Max Level caps it, and the varying plan then gives every region the error on screen"
        " the max level predicts at the nearest point. Varying against one level, traced: IoU"
        f" {im['varying_vs_one_level']['iou']:.4f}.",
        "",
        f"**A new view.** The eye {r['move']:g} unit along the row and the target {r['turn']:g} to the side:"
        f" a ceiling with {r['ceiling']['boxes_in_view']:,} boxes in view;"
        f" `core.rebuild.refine` re-evaluates the cells whose ceiling changed, reusing the other subtrees"
        f" ({r['reused_leaves']:,} leaves) and every previous sample, and gives the fresh build's ADF"
        f" ({'identical' if r['same_as_fresh_build'] else 'NOT identical'}); worst projected error of that"
        f" ADF from the new view {r['fresh_projected_error']['max']:.2f} px.",
        "",
        f"Varying: ![varying]({d['pictures']['varying']}) One level: ![one level]({d['pictures']['one_level']})"
        f" Mesh: ![mesh]({d['pictures']['mesh']})",
        "",
        f"Machine: {d['provenance']['machine']['cpus']} CPUs, load {d['provenance']['load']}; git"
        f" {d['provenance']['git']}. Seconds are single runs (ratios are what to read).",
        "",
    ]
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.view_row", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a smaller image and max level (a smoke test)")
    ap.add_argument("--out", type=Path, default=OUT, help="output folder (default docs/benchmarks)")
    args = ap.parse_args(argv)
    doc = run(args.quick, args.out)
    write_report(args.out, "view-row" + ("-quick" if args.quick else ""), doc, report(doc))
    print("done", file=sys.stderr)
