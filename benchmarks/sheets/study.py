"""Sheets show up, closed parts stay put: silhouettes and errors with the sheet shell on and off.

    python -m benchmarks.sheets [--quick] [--out DIR] [--before OLD/sheets.json]

Level-8 surface ADFs (default threshold), traced at 384² with the moderngl
renderer (Mesa llvmpipe here) and compared with the rasterised mesh from the
same camera (silhouette IoU):

* the tilted disc (the issue's: top cap of a 64-sided cylinder tilted 0.5 rad)
  from 35° and from 3° above its plane, at the default iteration cap (64) and
  at 512; and a sweep of the shell thickness;
* a closed 1 x 1 x 0.002 box plate (thinner than a cell), tilted and shifted
  off the lattice, and axis-aligned on the centre plane;
* a closed sphere with an attached open square sheet (mixed): the IoU, the
  triangles classified, and how far the field moved on the sphere away from
  the sheet (must be 0);
* the four shared meshes: band max error (against the field the ADF sampled
  and against the plain signed distance) and silhouette IoU, shell on vs off.

Writes ``sheets[-quick].json`` and ``sheets[-quick].md`` into ``--out`` (default ``docs/benchmarks``).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from adf_addon.core.build import build
from adf_addon.core.distance import SignedDistance
from adf_addon.core.mesh import Mesh
from adf_addon.core.params import BuildParams
from adf_addon.core.sampling import sample
from adf_addon.core.sheets import sheet_field
from adf_addon.core.stats import band_points, measure_error
from adf_addon.core.tolerance import tol

from ..common.provenance import git_revision, machine, versions
from ..tradeoff.shapes import REAL_MESHES, ROOT, SHARED
from . import scenes

LEVEL = 8


def _build(mesh, distance, level, thickness=None):
    t0 = time.perf_counter()
    adf = build(mesh, BuildParams(kind="surface", max_level=level, thickness=thickness), distance=distance)
    return adf, time.perf_counter() - t0


def without_sheet_leaves(adf):
    """The same samples read as a plain ADF (no sheet leaves): what the shell looks like without them."""
    from adf_addon.core.adf import ADF

    return ADF(adf.origin, adf.size, adf.max_level, adf.kind, adf.leaf_level, adf.sample_value, adf.params, adf.info)


def disc_rows(level: int, quick: bool) -> list[dict]:
    mesh = scenes.tilted_disc()
    distance = SignedDistance(mesh)
    rows = []
    off, _ = _build(mesh, distance, level, thickness=0.0)
    adf, seconds = _build(mesh, distance, level)
    h = adf.finest_cell
    default = tol.sheet_thickness_cells
    for label, a in (("off", off), ("on (default)", adf), ("default, no sheet leaves", without_sheet_leaves(adf))):
        for deg in (scenes.OBLIQUE_DEG, scenes.GRAZING_DEG):
            for max_iter in ((64,) if quick else (64, 512)):
                r = scenes.silhouette(a, mesh, scenes.plane_camera(mesh, deg), max_iter)
                rows.append({"mesh": "tilted disc", "shell": label, "thickness_cells": 0.0 if a is off else default,
                             "sheet_leaves": a.sheet_count, "rim_leaves": a.rim_count, "view": f"{deg:g}° above",
                             **r})
    if not quick:
        for cells in (0.1, 0.2, 0.5, 1.0):
            a, _ = _build(mesh, distance, level, thickness=cells * h)
            for deg in (scenes.OBLIQUE_DEG, scenes.GRAZING_DEG):
                r = scenes.silhouette(a, mesh, scenes.plane_camera(mesh, deg), 512)
                rows.append({"mesh": "tilted disc", "shell": f"{cells:g} cell", "thickness_cells": cells,
                             "sheet_leaves": a.sheet_count, "rim_leaves": a.rim_count, "view": f"{deg:g}° above",
                             **r})
    return rows


def plate_and_mixed_rows(level: int) -> tuple[list[dict], dict]:
    rows = []
    for name, mesh, views in (
        ("box plate 1x1x0.002, tilted", scenes.box_plate(True), ("iso", scenes.OBLIQUE_DEG)),
        ("box plate 1x1x0.002, on the centre plane", scenes.box_plate(False), ("iso",)),
        ("sphere + open square sheet", scenes.sphere_with_sheet(), ("iso",)),
        ("Blender Plane, rotation (0.4, 0.2, 0) applied", scenes.rotated_plane(), ("iso", scenes.GRAZING_DEG)),
    ):
        distance = SignedDistance(mesh)
        adf, seconds = _build(mesh, distance, level)
        for view in views:
            camera = scenes.iso_camera(mesh) if view == "iso" else scenes.plane_camera(mesh, view)
            r = scenes.silhouette(adf, mesh, camera, 512)
            rows.append({"mesh": name, "shell": "on (default)", "view": view if view == "iso" else f"{view:g}° above",
                         "sheet_faces": adf.info["sheets"]["faces"], "sheet_leaves": adf.sheet_count,
                         "rim_leaves": adf.rim_count, "build_seconds": seconds, **r})
        if name.startswith("sphere"):
            mixed = mixed_offset(mesh, distance, adf)
    return rows, mixed


def mixed_offset(mesh: Mesh, distance, adf) -> dict:
    """How far the shell moved the closed sphere: the field and the ADF at band points away from the sheet."""
    sheet = scenes.sheet_faces_of_mixed(mesh)
    field, sheets = sheet_field(distance, adf.info["sheets"]["thickness"], adf.finest_cell)
    outside_sheet = sheet & sheets.faces  # the part of the sheet outside the sphere (both probes outside)
    rng = np.random.default_rng(3)
    width = 2.0 * adf.finest_cell
    p = band_points(distance, width, 50_000, rng)
    plain = distance.signed(p)
    # Sphere points farther from every sheet triangle than the shell's half thickness plus the band.
    from adf_addon.core.sheets import SheetField

    sheet_only = SheetField(distance, type(sheets)(sheet, sheets.offset), 0.0)
    d_sheet = sheet_only.signed(p)  # min(d, d_sheet) — equals d_sheet where the sheet is nearer
    far = (np.abs(plain) <= width) & (np.abs(d_sheet - plain) < 1e-12) & (
        np.sqrt(sheet_only._sheet_tree.squared_distance(sheet_only._v, sheet_only._sheet_f, sheet_only._local(p))[0])
        > 0.5 * field.thickness + width)
    return {
        "sheet_triangles": int(sheet.sum()),
        "classified_sheet": int(sheets.faces.sum()),
        "sheet_triangles_outside_sphere_classified": int((outside_sheet & sheets.faces).sum()),
        "sheet_triangles_inside_sphere": int((sheet & ~sheets.faces).sum()),
        "sphere_triangles_classified": int((~sheet & sheets.faces).sum()),
        "far_band_points": int(far.sum()),
        "field_offset_far_max": float(np.abs(field.signed(p[far]) - plain[far]).max()),
        "adf_error_far_vs_plain_max": float(np.abs(sample(adf, p[far]) - plain[far]).max()),
        "finest_cell": adf.finest_cell,
    }


def shared_rows(level: int, names) -> list[dict]:
    rows = []
    for name in names:
        mesh = Mesh.from_file(SHARED / REAL_MESHES[name])
        distance = SignedDistance(mesh)
        row = {"mesh": name}
        for label, thickness in (("off", 0.0), ("on", None)):
            adf, seconds = _build(mesh, distance, level, thickness)
            err = measure_error(adf, distance, n_points=50_000)  # against the field it sampled
            rng = np.random.default_rng(11)
            width = 2.0 * adf.finest_cell
            p = band_points(distance, width, 50_000, rng)
            plain = distance.signed(p)
            keep = np.abs(plain) <= width
            vs_plain = float(np.abs(sample(adf, p[keep]) - plain[keep]).max())
            r = scenes.silhouette(adf, mesh, scenes.iso_camera(mesh), 512)
            row[label] = {"band_max": err["band"]["max"], "band_max_vs_plain": vs_plain, "iou": r["iou"],
                          "rim_leaves": adf.rim_count,
                          "sheet_faces": (adf.info["sheets"] or {}).get("faces", 0),
                          "sheet_area_fraction": (adf.info["sheets"] or {}).get("area_fraction", 0.0),
                          "cells": int(len(adf.leaf_level)), "build_seconds": seconds}
        row["band_ratio"] = row["on"]["band_max"] / row["off"]["band_max"]
        row["band_ratio_vs_plain"] = row["on"]["band_max_vs_plain"] / row["off"]["band_max_vs_plain"]
        row["iou_ratio"] = row["on"]["iou"] / row["off"]["iou"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def report(doc: dict) -> str:
    def g(x):
        return "–" if x is None else f"{x:.3g}" if isinstance(x, float) else str(x)

    lines = [
        "# Sheets: zero-thickness and sub-cell-thin parts",
        "",
        f"Generated by `python -m benchmarks.sheets` (git {doc['git']}, load average {doc['load_average'][0]:.1f}"
        f" on {doc['machine'].get('cpus', '?')} cores; Mesa llvmpipe). Level-{doc['level']} surface ADFs,"
        " default threshold, 384² frames, silhouette IoU of the traced ADF against the rasterised mesh with the"
        f" same camera. Shell: `BuildParams.thickness` (default {doc.get('default_cells', 0.1):g} finest cell;"
        " 0 = off), held between lattice planes by the *sheet leaves* (leaves whose corners lie on both sides"
        " of a sheet interpolate the signed distance to it: `core/sheets.py`). \"no sheet leaves\" reads the"
        " same samples as a plain ADF (no sheet leaves, no rim leaves), which is what the shell looked like"
        " before them. *Rim leaves* (`core/rims.py`, issue 26) hold a sheet's outline where it is; where the"
        " outline lies, looked at closely, and pictures of it: `docs/benchmarks/sheet-outlines.md`. See"
        " `docs/architecture.md`, \"Sheets\" and \"Rims\".",
        "",
        "## Pictures",
        "",
        "| mesh | shell | view | iteration cap | sheet leaves | rim leaves | IoU | mesh px | ADF px | capped px |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["pictures"]:
        lines.append(f"| {r['mesh']} | {r['shell']} | {r['view']} | {r['max_iter']} | {r.get('sheet_leaves', '–')} |"
                     f" {r.get('rim_leaves', '–')} | {r['iou']:.3f} | {r['mesh_pixels']} | {r['adf_pixels']} |"
                     f" {r['capped_pixels']} |")
    m = doc.get("mixed")
    if m:
        lines += [
            "",
            "## Mixed mesh: the sphere stays put",
            "",
            f"The sheet has {m['sheet_triangles']} triangles: {m['classified_sheet']} classified as sheet,"
            f" {m['sheet_triangles_inside_sphere']} inside the sphere left alone (both probes inside: invisible);"
            f" {m['sphere_triangles_classified']} of the sphere's triangles classified. At {m['far_band_points']}"
            f" band points (within two finest cells of the surface) farther than the shell plus the band from the"
            f" sheet, the field moved by at most {g(m['field_offset_far_max'])} and the ADF differs from the plain"
            f" signed distance by at most {g(m['adf_error_far_vs_plain_max'])} (finest cell {g(m['finest_cell'])}).",
        ]
    if doc.get("shared"):
        lines += [
            "",
            "## Shared meshes: shell on vs off",
            "",
            "Band max error within two finest cells of the surface, 50,000 fresh points, against the field the"
            " ADF sampled (what the stats report) and against the plain signed distance; IoU from the `iso` view"
            " of the mesh bounds at 384².",
            "",
            "| mesh | sheet triangles (area) | band max off | band max on | ratio | vs plain: off | on | ratio |"
            " IoU off | IoU on | ratio |",
            "|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in doc["shared"]:
            on, off = r["on"], r["off"]
            lines.append(
                f"| {r['mesh']} | {on['sheet_faces']} ({100 * on['sheet_area_fraction']:.3g}%) | {g(off['band_max'])}"
                f" | {g(on['band_max'])} | {r['band_ratio']:.3f} | {g(off['band_max_vs_plain'])} |"
                f" {g(on['band_max_vs_plain'])} | {r['band_ratio_vs_plain']:.3f} | {off['iou']:.4f} | {on['iou']:.4f}"
                f" | {r['iou_ratio']:.4f} |"
            )
    before = doc.get("before")
    if before:
        lines += [
            "",
            f"## Shared meshes against the previous head ({before['git']})",
            "",
            "The same rows of `--before`'s run (the head before rim leaves), shell on: issue 26 asks for band error"
            " and IoU within 0.1% of them.",
            "",
            "| mesh | rim leaves | band max before | now | ratio | IoU before | now | ratio |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for name, b in before["rows"].items():
            now = next(r for r in doc["shared"] if r["mesh"] == name)["on"]
            lines.append(f"| {name} | {now.get('rim_leaves', '–')} | {g(b['band_max'])} | {g(now['band_max'])} |"
                         f" {now['band_max'] / b['band_max']:.4f} | {b['iou']:.4f} | {now['iou']:.4f} |"
                         f" {now['iou'] / b['iou']:.5f} |")
    return "\n".join(lines) + "\n"


def _before(path: str | None) -> dict | None:
    """The shared meshes' shell-on rows of a previous run's ``sheets.json`` (``--before``)."""
    if not path:
        return None
    old = json.loads(Path(path).read_text())
    return {"git": old["git"], "rows": {r["mesh"]: r["on"] for r in old.get("shared", [])}}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.sheets", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="level 6, disc and Suzanne only (run by the tests)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks"), help="folder for sheets[-quick].json/.md")
    ap.add_argument("--before", help="a previous run's sheets.json: its shared meshes beside today's")
    args = ap.parse_args(argv)
    level = 6 if args.quick else LEVEL
    pictures = disc_rows(level, args.quick)
    mixed = None
    if not args.quick:
        more, mixed = plate_and_mixed_rows(level)
        pictures += more
    shared = shared_rows(level, ("suzanne",) if args.quick else tuple(REAL_MESHES))
    doc = {"level": level, "default_cells": tol.sheet_thickness_cells, "pictures": pictures, "mixed": mixed,
           "shared": shared, "machine": machine(),
           "versions": versions(), "git": git_revision(), "load_average": os.getloadavg(),
           "before": _before(args.before)}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "sheets-quick" if args.quick else "sheets"
    (out / f"{stem}.json").write_text(json.dumps(doc, indent=1))
    (out / f"{stem}.md").write_text(report(doc))


if __name__ == "__main__":
    main()
