"""The operations issue's bakes, measured: error against the reference field, leaves, time.

    python -m benchmarks.operations [--quick] [--out DIR]

Four level-8 surface bakes (default threshold), each operand built from its
mesh at level 8 first: the bunny ∪ a sphere, Suzanne − a cylinder, Spot ∩ a
box, and a smooth union of two tori (blend 0.15). The *reference field* is
the same formula (``adf_addon.fields``) on the operands' exact signed
distances (libigl, the meshes'); every error is max |ADF − reference| at
20,000 fresh points within two finest cells of the new surface
(``fields.bake.error_vs_field``). The issue's figure is *bake error ≤ the
threshold + the operands' own measured error* (each operand's max error
against its own exact field, the same way). The bake's time is compared with
building the bunny from its mesh at the same level, same run.

Blender's SDF grid nodes as peers, the pictures and the live stack are not
measured here yet (see the report's header).

Writes ``operations[-quick].json`` and ``.md`` into ``--out`` (default ``docs/benchmarks``).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from adf_addon.core import BuildParams, Mesh, SignedDistance, build
from adf_addon.core.stats import summary
from adf_addon.fields import Operand, bake, combine, offset, shell
from adf_addon.fields.bake import band_samples, error_vs_field
from adf_addon.fields.field import Field

from ..common.provenance import git_revision, machine, versions
from ..common.report_files import write_report
from ..tradeoff.shapes import ROOT, SHARED
from . import peers

LEVEL = 8
#: The bakes the issue's first figure names.
FIGURE_SCENES = ("bunny ∪ sphere", "Suzanne − cylinder", "Spot ∩ box", "smooth union of two tori (blend 0.15)")


class Exact(Field):
    """A mesh's exact signed distance as a field: the reference's operands."""

    def __init__(self, distance: SignedDistance):
        self.distance = distance

    def signed(self, points):
        return self.distance.signed(np.asarray(points, dtype=np.float64))

    def bounds(self):
        return self.distance.mesh.bounds

    def description(self):
        return {"exact": "libigl"}


def _mesh(tm) -> Mesh:
    return Mesh.from_arrays(np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64))


def _size(mesh) -> float:
    lo, hi = mesh.bounds
    return float((hi - lo).max())


def scenes() -> dict:
    """name -> (operation, options, [Mesh, ...], figures): generated operands placed against the real meshes.

    ``options``: ``blend`` (booleans), ``distance`` (offset), ``thickness`` (shell, inward); ``figures``:
    ``exact_boolean`` (closed operands: the silhouette against Blender's Exact boolean), ``wall`` (the shell's
    thickness on its exported mesh).
    """
    import trimesh

    def real(name):
        return Mesh.from_file(SHARED / name)

    bunny, suzanne, spot = real("stanford-bunny.obj"), real("suzanne.obj"), real("spot.obj")

    def around(mesh, fraction, offset):
        lo, hi = mesh.bounds
        return (lo + hi) / 2 + np.asarray(offset) * (hi - lo), float((hi - lo).max()) * fraction

    c, r = around(bunny, 0.3, (0.35, 0.3, 0.0))
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=r)
    sphere.apply_translation(c)
    c, r = around(suzanne, 0.12, (0.0, 0.0, 0.1))
    cylinder = trimesh.creation.cylinder(radius=r, height=4.0 * float(np.ptp(suzanne.bounds, axis=0).max()),
                                         sections=64)
    cylinder.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    cylinder.apply_translation(c)
    lo, hi = spot.bounds
    box = trimesh.creation.box(extents=(hi - lo) * (0.8, 0.6, 0.9))
    box.apply_translation((lo + hi) / 2 + (hi - lo) * (0.15, 0.1, 0.0))
    torus_a = trimesh.creation.torus(major_radius=0.6, minor_radius=0.2, major_sections=96, minor_sections=48)
    torus_b = torus_a.copy()
    torus_b.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    torus_b.apply_translation((0.6, 0.0, 0.0))
    # Closed generated operands for the Exact boolean: a sphere and a torus, a cube and a cylinder.
    ball = trimesh.creation.icosphere(subdivisions=5, radius=0.5)
    ring = trimesh.creation.torus(major_radius=0.55, minor_radius=0.18, major_sections=96, minor_sections=48)
    ring.apply_translation((0.35, 0.0, 0.1))
    cube = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    drill = trimesh.creation.cylinder(radius=0.3, height=1.6, sections=96)
    drill.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0]))
    drill.apply_translation((0.0, 0.1, 0.15))
    ring_closed = _mesh(torus_a)
    return {
        "bunny ∪ sphere": ("union", {}, [bunny, _mesh(sphere)], ()),
        "Suzanne − cylinder": ("difference", {}, [suzanne, _mesh(cylinder)], ()),
        "Spot ∩ box": ("intersection", {}, [spot, _mesh(box)], ()),
        "smooth union of two tori (blend 0.15)": ("union", {"blend": 0.15}, [_mesh(torus_a), _mesh(torus_b)], ()),
        "Spot offset by +2 %": ("offset", {"distance": 0.02 * _size(spot)}, [spot], ()),
        "torus shell, 2 % inward": ("shell", {"thickness": 0.02 * _size(ring_closed)}, [ring_closed], ("wall",)),
        "sphere ∪ torus (closed)": ("union", {}, [_mesh(ball), _mesh(ring)], ("exact_boolean",)),
        "cube − cylinder (closed)": ("difference", {}, [_mesh(cube), _mesh(drill)], ("exact_boolean",)),
    }


def _fields(operation: str, options: dict, operands: list):
    """The field of ``operation`` on ``operands`` (ADF operands or exact fields)."""
    if operation == "offset":
        return offset(operands[0], options["distance"])
    if operation == "shell":
        return shell(operands[0], options["thickness"], "inward")
    return combine(operation, operands, blend=options.get("blend", 0.0))


def run_scene(name: str, operation: str, options: dict, meshes: list, figures: tuple, level: int,
              folder: Path, pictures: Path, with_peers: bool) -> dict:
    distances = [SignedDistance(m) for m in meshes]
    t0 = time.perf_counter()
    adfs = [build(m, BuildParams(kind="surface", max_level=level), distance=d) for m, d in zip(meshes, distances,
                                                                                             strict=True)]
    operand_seconds = time.perf_counter() - t0
    own = [error_vs_field(a, Exact(d))["max"] for a, d in zip(adfs, distances, strict=True)]
    field = _fields(operation, options, [Operand(a, name=f"operand {i}") for i, a in enumerate(adfs)])
    t0 = time.perf_counter()
    baked = bake(field, max_level=level, error=None, kind="surface")
    seconds = time.perf_counter() - t0
    reference = _fields(operation, options, [Exact(d) for d in distances])
    vs_ref = error_vs_field(baked, reference)
    bound = baked.info["threshold"] + max(own)
    row = {"scene": name, "operation": operation, "options": options, "level": level, "leaves": baked.leaf_count,
           "threshold": baked.info["threshold"], "finest_cell": baked.finest_cell,
           "operands_own_error": own, "error_vs_reference": vs_ref["max"], "p99_vs_reference": vs_ref["p99"],
           "rms_vs_reference": vs_ref["rms"], "error_vs_field": baked.info["error_vs_field"]["max"], "bound": bound,
           "met": bool(vs_ref["max"] <= bound), "bake_seconds": seconds, "operand_build_seconds": operand_seconds,
           "stored_bytes": int(baked.bytes_stored()["total"]), "resident_bytes": int(summary(baked)["bytes_resident"]),
           "threshold_unmet_leaves": (baked.info.get("threshold_unmet") or {}).get("leaves")}
    if "wall" in figures:
        row["wall"] = peers.shell_thickness(baked, distances[0], options["thickness"])
    scene_dir = folder / f"scene{abs(hash(name)) % 10**8}"
    scene_dir.mkdir(parents=True, exist_ok=True)
    jobs = peers.sdf_jobs(operation, meshes, baked.finest_cell, scene_dir, options) if with_peers else []
    if "exact_boolean" in figures and with_peers:
        exact_out = scene_dir / "exact.npz"
        jobs.append({"kind": "exact_boolean", "operation": operation, "operands": jobs[0]["operands"],
                     "out": str(exact_out)})
    results = peers.run_blender(jobs) if jobs else []
    points, ref_values = band_samples(baked, reference)
    node = []
    for job, res in zip(jobs, results, strict=True):
        if job["kind"] == "sdf" and "error" not in res:
            node.append({"operation": job["operation"], "iterations": job.get("iterations"),
                         "seconds": res["seconds"], "grid_mem_bytes": res.get("grid_mem_bytes"),
                         "active_voxels": res.get("active_voxels"),
                         "error": peers.grid_error(job["out"], points, ref_values)})
        elif job["kind"] == "exact_boolean":
            with np.load(job["out"]) as a:
                box = Mesh.from_arrays(a["vertices"], a["faces"]).bounds
                row["exact_boolean"] = {"triangles": res["triangles"], "views": peers.silhouettes(
                    baked, a["vertices"], a["faces"], peers.views(*box))}
    if node:
        row["node"] = min(node, key=lambda r: r["error"]["rms"])  # a fillet: the iteration count closest
        row["node_tried"] = node
    lo = np.min([m.bounds[0] for m in meshes], axis=0)
    hi = np.max([m.bounds[1] for m in meshes], axis=0)
    row["picture"] = _picture(baked, name, pictures, lo, hi)
    return row


def _picture(adf, name: str, folder: Path, lo: np.ndarray, hi: np.ndarray) -> str:
    """One traced view of the bake (``operations-<name>.png``), framing the operands' box ``[lo, hi]``."""
    from adf_addon.shading.png import write_png

    from ..scene import scene as sc

    cam = peers.views(lo, hi, size=(320, 320))[0]
    img = sc.render_adfs([(adf, None, np.eye(4))], cam, (320, 320))
    rgba = img.color.copy()
    rgba[~img.mask] = (255, 255, 255, 255)
    slug = "".join(ch if ch.isalnum() else "-" for ch in name.lower()).strip("-")
    while "--" in slug:
        slug = slug.replace("--", "-")
    path = folder / f"operations-{slug}.png"
    write_png(str(path), rgba)
    return path.name


def bunny_build_seconds(level: int) -> float:
    mesh = Mesh.from_file(SHARED / "stanford-bunny.obj")
    t0 = time.perf_counter()
    build(mesh, BuildParams(kind="surface", max_level=level))
    return time.perf_counter() - t0


def report(doc: dict) -> str:
    def g(x):
        return "—" if x is None else f"{x:.3g}"

    def mib(x):
        return "—" if x is None else f"{x / 2**20:.2f}"

    lines = [
        "# Field operations: bakes against the reference field, and Blender's SDF grid nodes",
        "",
        f"Generated by `python -m benchmarks.operations` (git {doc['git']}, {doc['machine'].get('cpus', '?')} cores). "
        f"Level-{doc['level']} surface ADFs at the default threshold; operands built from their meshes at the same "
        "level; errors are max |ADF − field| at 20,000 fresh points within two finest cells of the new surface. "
        "*Reference*: the same formula on the operands' exact signed distances. *Bound*: the bake's threshold plus "
        "the operands' own largest error (the issue's figure). The live operation stack in the viewport is "
        "measured in `stack.md`.",
        "",
        "| scene | leaves | threshold | finest cell | operands' own error | vs reference | p99 | vs field | bound "
        "| met | bake s | leaves the threshold missed at max level |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["rows"]:
        lines.append(f"| {r['scene']} | {r['leaves']} | {g(r['threshold'])} | {g(r['finest_cell'])} | "
                     f"{', '.join(g(x) for x in r['operands_own_error'])} | {g(r['error_vs_reference'])} | "
                     f"{g(r['p99_vs_reference'])} | {g(r['error_vs_field'])} | {g(r['bound'])} | "
                     f"{'yes' if r['met'] else 'no'} | {r['bake_seconds']:.2f} | {r['threshold_unmet_leaves']} |")
    slowest = max(r["bake_seconds"] for r in doc["rows"])
    lines += ["", f"Building the bunny from its mesh at level {doc['level']}, same run: "
              f"{doc['bunny_build_seconds']:.2f} s; the slowest bake: {slowest:.2f} s."]
    figure = [r for r in doc["rows"] if r["scene"] in FIGURE_SCENES]
    missed = [r for r in doc["rows"] if not r["met"]]
    if figure:
        lines += ["", f"The issue's figure names the first four bakes: {sum(r['met'] for r in figure)} of"
                  f" {len(figure)} within the bound. The others are measured the same way."]
    if missed:
        lines += ["Over the bound: " + "; ".join(
            f"{r['scene']} at {r['error_vs_reference'] / r['bound']:.2f}x the bound (its bake's error against"
            f" its own field {g(r['error_vs_field'])} for a threshold of {g(r['threshold'])}:"
            f" {r['threshold_unmet_leaves']} leaves are reported where level {r['level']} cannot reach the"
            " threshold, at creases)" for r in missed) + "."]
    lines += _peers_section(doc, g, mib) + _exact_section(doc) + _wall_section(doc, g)
    pics = [r for r in doc["rows"] if r.get("picture")]
    if pics:
        lines += ["", "## Pictures (the bakes, traced)", ""]
        lines += [f"{r['scene']}: ![{r['scene']}]({r['picture']})" for r in pics]
    return "\n".join(lines) + "\n"


def _table(title: str, intro: list, header: str, rows: list) -> list:
    """A report section: its title, intro lines, a table with ``header`` (cells joined by ``|``) and ``rows``."""
    if not rows:
        return []
    cells = header.count("|") + 1
    return ["", f"## {title}", "", *intro, "", f"| {header} |", "|" + "---|" * cells, *rows]


def _peers_section(doc: dict, g, mib) -> list:
    rows = []
    for r in (r for r in doc["rows"] if r.get("node")):
        n, e = r["node"], r["node"]["error"]
        label = n["operation"] + (f" ({n['iterations']} iterations)" if n.get("iterations") else "")
        rows.append(f"| {r['scene']} | {label} | {n['seconds']:.2f} | {g(e['max'])} | {g(e['rms'])} |"
                    f" {mib(e['mem_bytes'])} | {r['operand_build_seconds'] + r['bake_seconds']:.2f} |"
                    f" {g(r['error_vs_reference'])} | {g(r['rms_vs_reference'])} | {mib(r['stored_bytes'])} |"
                    f" {mib(r['resident_bytes'])} |")
    intro = [
        f"Blender {doc.get('blender') or ''}: *Mesh to SDF Grid* of each operand at the bake's finest voxel size"
        " (band 3 voxels, more for offsets), then *SDF Grid Boolean*; *SDF Grid Offset* for the offset; the grid"
        " minus its offset for the inward shell; a union then *SDF Grid Fillet* for the smooth union (it smooths"
        " concave seams by iterations, not by a blend radius: of 1, 3, 10 and 30 iterations the one closest to"
        " the reference is shown, and its error is mostly that difference in shape). Each grid is sampled"
        " trilinearly at the very points our error is measured at, against the same reference"
        " (`benchmarks/operations/peers.py`). Time: the node tree's evaluation with the operands' grids; ours:"
        " the operands' builds plus the bake. Memory: OpenVDB's in-memory size; ours: the stored arrays and the"
        " resident size (`stats.bytes_resident`)."]
    return _table("Peers: Blender's SDF Grid Boolean, SDF Grid Offset and SDF Grid Fillet", intro,
                  "scene | node | node s | node max error | node rms | node MiB | ours s (operands + bake) |"
                  " ours max error | ours rms | ours stored MiB | ours resident MiB", rows)


def _exact_section(doc: dict) -> list:
    rows = []
    for r in (r for r in doc["rows"] if r.get("exact_boolean")):
        ious = [v["iou"] for v in r["exact_boolean"]["views"]]
        rows.append(f"| {r['scene']} | {r['exact_boolean']['triangles']:,} | {', '.join(f'{x:.4f}' for x in ious)}"
                    f" | {min(ious):.4f} | {'yes' if min(ious) >= 0.99 else 'no'} |")
    return _table("Closed operands, baked, against Blender's Exact mesh boolean (bar: IoU >= 0.99)",
                  ["The bake traced (`adf_addon.gl`) and the Exact solver's mesh rasterised by the same three"
                   " cameras."],
                  "scene | Exact triangles | IoU per view | worst | met", rows)


def _wall_section(doc: dict, g) -> list:
    rows = []
    for r in (r for r in doc["rows"] if r.get("wall")):
        w = r["wall"]
        rows.append(f"| {r['scene']} | {g(w['thickness'])} | {g(w['finest_cell'])} | {w['outer_vertices']:,} /"
                    f" {w['inner_vertices']:,} | {g(w['wall_min'])}–{g(w['wall_max'])} | {w['max_cells']:.2f} cells |"
                    f" {w['p99_cells']:.2f} cells | {'yes' if w['max_cells'] <= 1.0 else 'no'} |")
    return _table("Shell wall thickness on the exported mesh (bar: within one finest cell)",
                  ["*ADF to Mesh* of the bake (adaptivity 0); at each outer-skin vertex, the distance to the inner"
                   " skin's triangles against the thickness."],
                  "scene | thickness | finest cell | outer / inner vertices | wall min–max | max deviation from t |"
                  " p99 | met", rows)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.operations", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="level 5, the tori and the closed scenes (run by the tests)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks"), help="folder for the .json/.md/.png")
    ap.add_argument("--no-peers", action="store_true", help="skip Blender's nodes and Exact boolean")
    ap.add_argument("--report-only", action="store_true", help="rewrite the report from the committed JSON")
    args = ap.parse_args(argv)
    if args.report_only:
        import json

        stem = "operations-quick" if args.quick else "operations"
        doc = json.loads((Path(args.out) / f"{stem}.json").read_text())
        write_report(args.out, stem, doc, report(doc))
        return
    level = 5 if args.quick else LEVEL
    chosen = scenes()
    if args.quick:
        chosen = {k: v for k, v in chosen.items() if "tori" in k or "closed" in k or "shell" in k}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="adf-ops-") as tmp:
        rows = [run_scene(name, *spec, level, Path(tmp), out, not args.no_peers) for name, spec in chosen.items()]
    doc = {"git": git_revision(), "machine": machine(), "versions": versions(), "level": level, "rows": rows,
           "bunny_build_seconds": bunny_build_seconds(level), "blender": versions().get("bpy")}
    write_report(args.out, "operations-quick" if args.quick else "operations", doc, report(doc))


if __name__ == "__main__":
    main()
