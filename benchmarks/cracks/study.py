"""Cracks study (seed 4.4.1): C0 cracks where leaves of different levels meet, and three remedies.

For each case (mesh, kind, level) it builds the ADF, finds clean zoomed-in
views of level transitions (``benchmarks.render.closeups``) and counts the
pixels left empty there by three tracers (``benchmarks.render.tracers``):
``plain`` (hit when |d - c| < eps: a crack is a hole), ``seed`` (Algorithm
4.1's d - c < eps), both edits of the sphere march the project traced with
before issue 15, and ``bracket`` (the project's tracer, which draws a crack's
wall; its wall pixels are counted instead). Then it applies

* (a) the seed's eps cover: the same ADF traced with a larger eps;
* (b) subdivision: a rebuild with a 4x smaller error threshold, and the seed's
  own proposal, splitting the largest leaves at the cracks until every jump
  near the surface is below eps (``benchmarks.render.split``);
* (c) ``core.crack_free.constrain_t_junctions``: T-junction samples set to the
  coarse leaf's interpolant, which makes the field C0;

and reports for each the crack pixels, the jump across coarse/fine faces, the
memory (stored bytes, GPU bytes) and the error (against the exact distance).

    .venv/bin/python -m benchmarks.cracks            # docs/benchmarks/cracks.md (+ json, pictures), ~9 min
    .venv/bin/python -m benchmarks.cracks --quick    # one small case into --out
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from ..render import closeups, tracers
from ..render.benchmark import RELATIVE_ERROR, ROOT, SHARED, _git_revision, _versions

OUT = ROOT / "docs" / "benchmarks"
#: (name, mesh, kind, level) of every case.
CASES = (
    ("bunny", str(SHARED / "stanford-bunny.obj"), "boundary", 6),
    ("bunny", str(SHARED / "stanford-bunny.obj"), "boundary", 7),
    ("bunny", str(SHARED / "stanford-bunny.obj"), "boundary", 8),
    ("bunny", str(SHARED / "stanford-bunny.obj"), "surface", 8),
    ("spot", str(SHARED / "spot.obj"), "boundary", 8),
    ("torus", "demo:torus", "boundary", 7),
)
QUICK_CASES = (("bunny", str(SHARED / "stanford-bunny.obj"), "boundary", 6),)
#: Cases that get a picture sheet (``cracks-<name>-<kind>-<level>.png``).
PICTURE_CASES = {("bunny", "boundary", 8), ("bunny", "surface", 8)}
#: eps of the cover sweep, in finest cells (0.05 is the tracer's default).
EPS_CELLS = (0.05, 0.1, 0.2, 0.4, 0.8)
DEFAULT_EPS_CELLS = 0.05
#: Rounds of remedy (b)'s splitting: each round splits the coarse leaves still over eps.
SPLIT_ROUNDS = 16


def field_facts(adf, distance, eps: float) -> dict:
    """Memory, error and face jumps of one field."""
    from adf_addon.core.crack_free import face_jumps
    from adf_addon.core.stats import measure_error
    from adf_addon.gpu import pack

    fj = face_jumps(adf)
    near = np.minimum(np.abs(fj.fine_value), np.abs(fj.coarse_value)) <= fj.jump  # where a crack can open
    jump = fj.jump[near] / adf.finest_cell
    err = measure_error(adf, distance, n_points=50_000)
    return {
        "leaves": adf.leaf_count, "samples": adf.sample_count, "bytes_stored": adf.bytes_stored()["total"],
        "bytes_gpu_grid": int(pack(adf, layout="grid").bytes["total"]),
        "error_box_max": err["box"]["max"], "error_band_max": err["band"]["max"], "error_band_rms": err["band"]["rms"],
        "coarse_fine_faces": fj.faces,
        "jump_near_surface_max_cells": float(jump.max()) if len(jump) else 0.0,
        "jump_near_surface_p99_cells": float(np.percentile(jump, 99)) if len(jump) else 0.0,
        "faces_points_over_eps": int((fj.jump[near] > eps).sum()),
        "gap_points": int(fj.gap.sum()),
        "exact_queries_added": int(adf.info.get("split_queries", 0)),
    }


def trace_counts(renderer, adf, views, size, eps: float, tracer: str, ref_images=None, keep: bool = False):
    """Crack pixels of one field and tracer summed over the views (and the depth shift against reference frames).

    Returns ``(totals, frames)``: ``frames`` holds every view's full ``TraceImage``
    when ``keep`` (the reference frames), else every view's colour with empty
    pixels red and walls magenta (for the picture sheet).
    """
    from adf_addon.shading.trace_settings import TraceSettings

    total = {"empty": 0, "pinholes": 0, "capped": 0, "walls": 0, "empty_per_view": []}
    shifts, frames = [], []
    for k, camera in enumerate(views):
        img = renderer.render(camera, size, TraceSettings(eps=eps))
        counts = closeups.crack_pixels(img)
        for key, v in counts.items():
            total[key] += v
        total["empty_per_view"].append(counts["empty"])
        walls = closeups.wall_mask(adf, img, eps) if tracer == "bracket" else None
        if walls is not None:
            total["walls"] += int(walls.sum())
        if ref_images is not None:
            shifts.append(closeups.depth_shift(img, ref_images[k], adf.size))
        frames.append(img if keep else _marked(img, walls))
    shifts = [s for s in shifts if s["mean"] is not None]
    if shifts:
        # Mean over views, worst view's p99, and the single worst pixel (a ray that ends on another fold).
        total["depth_shift_mean_cells"] = float(np.mean([s["mean"] for s in shifts])) / adf.finest_cell
        total["depth_shift_p99_cells"] = max(s["p99"] for s in shifts) / adf.finest_cell
        total["depth_shift_max_cells"] = max(s["max"] for s in shifts) / adf.finest_cell
    return total, frames


def _marked(img, walls=None) -> np.ndarray:
    """(H, W, 4) uint8 colour of a frame with its empty pixels red and its wall pixels magenta."""
    rgba = img.color.copy()
    rgba[..., 3] = 255
    rgba[~img.hit_mask] = (255, 0, 0, 255)
    if walls is not None:
        rgba[walls] = (255, 0, 255, 255)
    return rgba


def _renderers(adf):
    from adf_addon.gl.renderer import TraceRenderer

    return {t: TraceRenderer(adf, layout="grid", search_path=tracers.search_path(t)) for t in tracers.TRACERS}


def study_case(name, spec, kind, level, views_wanted, pixels, picture_dir=None) -> dict:
    from adf_addon.cli.commands import load_mesh
    from adf_addon.core import BuildParams, SignedDistance, build
    from adf_addon.core.crack_free import constrain_t_junctions
    from adf_addon.gl.renderer import TraceRenderer

    from ..render import split as render_split

    t0 = time.perf_counter()
    mesh = load_mesh(spec)
    distance = SignedDistance(mesh)
    lo, hi = mesh.bounds
    error = RELATIVE_ERROR * float((hi - lo).max())
    adf = build(mesh, BuildParams(kind=kind, max_level=level, error=error), distance=distance)
    eps = DEFAULT_EPS_CELLS * adf.finest_cell
    size = (pixels, pixels)
    case = {"name": name, "mesh": spec, "kind": kind, "max_level": level, "error_param": error,
            "finest_cell": adf.finest_cell, "pixels": pixels}

    base = _renderers(adf)
    # Views are chosen with the sphere march the project traced with before issue 15 (whose cracks the
    # study was made for; its iteration count tells a ray that starts inside), so a crack the leaf-aware
    # tracer opened would show here as its empty pixels instead of costing the view.
    chooser = TraceRenderer(adf, layout="grid", search_path=tracers.search_path("sphere"))
    try:
        views = closeups.clean_views(chooser, adf, mesh, size, views_wanted)
    finally:
        chooser.release()
    case["views"] = len(views)
    _, ref_images = trace_counts(base["bracket"], adf, views, size, eps, "bracket", keep=True)

    # (a) eps cover: the original field, larger eps; depth shift against the project's tracer at the default eps.
    case["eps_sweep"] = []
    for cells in EPS_CELLS:
        row = {"eps_cells": cells}
        for t in tracers.TRACERS:
            row[t], _ = trace_counts(base[t], adf, views, size, cells * adf.finest_cell, t, ref_images)
        case["eps_sweep"].append(row)

    # (b), (c): other fields, traced at the default eps.
    t_b = time.perf_counter()
    finer = build(mesh, BuildParams(kind=kind, max_level=level, error=error / 4), distance=distance)
    seconds_finer = time.perf_counter() - t_b
    t_b = time.perf_counter()
    split, rounds = render_split.refine_cracks(adf, distance, eps, max_rounds=SPLIT_ROUNDS)
    seconds_split = time.perf_counter() - t_b
    t_b = time.perf_counter()
    constrained = constrain_t_junctions(adf)
    seconds_c = time.perf_counter() - t_b
    fields = {
        "none": (adf, None),
        "(b) rebuild, error / 4": (finer, seconds_finer),
        "(b) split crack leaves to eps": (split, seconds_split),
        "(c) constrain T-junctions": (constrained, seconds_c),
    }
    case["split_rounds"] = rounds
    case["remedies"] = {}
    pictures = {}
    for label, (field, seconds) in fields.items():
        entry = {"facts": field_facts(field, distance, eps), "seconds": seconds}
        rs = base if field is adf else _renderers(field)
        try:
            for t in tracers.TRACERS:
                entry[t], pictures[label, t] = trace_counts(rs[t], field, views, size, eps, t, ref_images)
        finally:
            if rs is not base:
                for r in rs.values():
                    r.release()
        case["remedies"][label] = entry
    if picture_dir is not None and views:
        # The view with the most cracks for the plain tracer, cropped around them.
        k = int(np.argmax(case["remedies"]["none"]["plain"]["empty_per_view"]))
        from adf_addon.shading.trace_settings import TraceSettings

        extra = {"levels": _marked(base["bracket"].render(views[k], size, TraceSettings(mode="levels"))),
                 "cover": _marked(base["plain"].render(views[k], size, TraceSettings(eps=0.4 * adf.finest_cell)))}
        file = f"cracks-{name}-{kind}-{level}.png"
        case["picture"] = _picture(picture_dir / file, k, pictures, extra)
    for r in base.values():
        r.release()
    case["seconds"] = time.perf_counter() - t0
    return case


def _picture(path: Path, k: int, pictures: dict, extra: dict) -> str:
    """A 3x2 sheet of view ``k`` around its cracks, at full resolution (1-pixel cracks stay visible).

    Top: leaf levels | plain tracer | project tracer (walls magenta); bottom:
    plain tracer with eps = 0.4 finest cell | after the split | after the constraint.
    """
    from adf_addon.shading.png import write_png

    panels = [extra["levels"], pictures["none", "plain"][k], pictures["none", "bracket"][k], extra["cover"],
              pictures["(b) split crack leaves to eps", "plain"][k], pictures["(c) constrain T-junctions", "plain"][k]]
    h, w = panels[1].shape[:2]
    red = np.all(panels[1][..., :3] == (255, 0, 0), axis=-1)
    # Centre on the 1/8-wide block holding the most crack pixels (a centroid could fall between cracks).
    b = min(h, w) // 8
    blocks = red[: b * 8, : b * 8].reshape(8, b, 8, b).sum(axis=(1, 3))
    by, bx = np.unravel_index(int(np.argmax(blocks)), blocks.shape)
    cy, cx = (by * b + b // 2, bx * b + b // 2) if red.any() else (h // 2, w // 2)
    half = min(h, w) // 4
    y0, x0 = int(np.clip(cy - half, 0, h - 2 * half)), int(np.clip(cx - half, 0, w - 2 * half))
    crops = [p[y0:y0 + 2 * half, x0:x0 + 2 * half] for p in panels]
    sheet = np.concatenate([np.concatenate(crops[:3], axis=1), np.concatenate(crops[3:], axis=1)], axis=0)
    write_png(str(path), np.ascontiguousarray(sheet))
    return path.name


def main() -> None:
    from . import report as render_cracks_report

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one small case (bunny, boundary, level 6, 4 views, 256 px)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    cases = QUICK_CASES if args.quick else CASES
    views, pixels = (4, 256) if args.quick else (12, 512)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    results = []
    for name, spec, kind, level in cases:
        picture_dir = args.out if (not args.quick and (name, kind, level) in PICTURE_CASES) else None
        results.append(study_case(name, spec, kind, level, views, pixels, picture_dir))
        r = results[-1]
        print(f"{name} {kind} L{level}: {r['views']} views, {r['seconds']:.0f} s; plain empty px "
              + ", ".join(f"{k}: {v['plain']['empty']}" for k, v in r["remedies"].items()), file=sys.stderr)
    from adf_addon.gl.context import describe

    data = {"generated": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "quick": args.quick, "git": _git_revision(),
            "versions": _versions(), "gl": describe(), "relative_error": RELATIVE_ERROR, "eps_cells": EPS_CELLS,
            "default_eps_cells": DEFAULT_EPS_CELLS, "seconds": time.perf_counter() - t0, "cases": results}
    stem = "cracks-quick" if args.quick else "cracks"
    (args.out / f"{stem}.json").write_text(json.dumps(data, indent=1))
    (args.out / f"{stem}.md").write_text(render_cracks_report.report(data))
    print(f"wrote {args.out / stem}.md in {data['seconds']:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
