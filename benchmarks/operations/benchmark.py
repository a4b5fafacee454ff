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
import time

import numpy as np

from adf_addon.core import BuildParams, Mesh, SignedDistance, build
from adf_addon.fields import Operand, bake, combine
from adf_addon.fields.bake import error_vs_field
from adf_addon.fields.field import Field

from ..common.provenance import git_revision, machine, versions
from ..common.report_files import write_report
from ..tradeoff.shapes import ROOT, SHARED

LEVEL = 8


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


def scenes() -> dict:
    """name -> (operation, blend, [Mesh, ...]): generated operands placed against the real meshes."""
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
    return {
        "bunny ∪ sphere": ("union", 0.0, [bunny, _mesh(sphere)]),
        "Suzanne − cylinder": ("difference", 0.0, [suzanne, _mesh(cylinder)]),
        "Spot ∩ box": ("intersection", 0.0, [spot, _mesh(box)]),
        "smooth union of two tori (blend 0.15)": ("union", 0.15, [_mesh(torus_a), _mesh(torus_b)]),
    }


def run_scene(name: str, operation: str, blend: float, meshes: list, level: int) -> dict:
    distances = [SignedDistance(m) for m in meshes]
    t0 = time.perf_counter()
    adfs = [build(m, BuildParams(kind="surface", max_level=level), distance=d) for m, d in zip(meshes, distances,
                                                                                             strict=True)]
    operand_seconds = time.perf_counter() - t0
    own = [error_vs_field(a, Exact(d))["max"] for a, d in zip(adfs, distances, strict=True)]
    field = combine(operation, [Operand(a, name=f"operand {i}") for i, a in enumerate(adfs)], blend=blend)
    t0 = time.perf_counter()
    baked = bake(field, max_level=level, error=None, kind="surface")
    seconds = time.perf_counter() - t0
    reference = combine(operation, [Exact(d) for d in distances], blend=blend)
    vs_ref = error_vs_field(baked, reference)
    bound = baked.info["threshold"] + max(own)
    return {"scene": name, "operation": operation, "blend": blend, "level": level, "leaves": baked.leaf_count,
            "threshold": baked.info["threshold"], "finest_cell": baked.finest_cell,
            "operands_own_error": own, "error_vs_reference": vs_ref["max"], "p99_vs_reference": vs_ref["p99"],
            "error_vs_field": baked.info["error_vs_field"]["max"], "bound": bound,
            "met": bool(vs_ref["max"] <= bound), "bake_seconds": seconds, "operand_build_seconds": operand_seconds,
            "threshold_unmet_leaves": (baked.info.get("threshold_unmet") or {}).get("leaves")}


def bunny_build_seconds(level: int) -> float:
    mesh = Mesh.from_file(SHARED / "stanford-bunny.obj")
    t0 = time.perf_counter()
    build(mesh, BuildParams(kind="surface", max_level=level))
    return time.perf_counter() - t0


def report(doc: dict) -> str:
    def g(x):
        return "—" if x is None else f"{x:.3g}"

    lines = [
        "# Field operations: bakes against the reference field",
        "",
        f"Generated by `python -m benchmarks.operations` (git {doc['git']}, {doc['machine'].get('cpus', '?')} cores). "
        f"Level-{doc['level']} surface ADFs at the default threshold; operands built from their meshes at the same "
        "level; errors are max |ADF − field| at 20,000 fresh points within two finest cells of the new surface. "
        "*Reference*: the same formula on the operands' exact signed distances. *Bound*: the bake's threshold plus "
        "the operands' own largest error (the issue's figure). Not measured yet: Blender's SDF Grid Boolean / "
        "Offset / Fillet as peers, memory, pictures (issue 23 stays open for them and the live stack).",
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
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.operations", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="level 5, the tori only (run by the tests)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks"), help="folder for the .json/.md")
    args = ap.parse_args(argv)
    level = 5 if args.quick else LEVEL
    chosen = scenes()
    if args.quick:
        chosen = {k: v for k, v in chosen.items() if "tori" in k}
    rows = [run_scene(name, *spec, level) for name, spec in chosen.items()]
    doc = {"git": git_revision(), "machine": machine(), "versions": versions(), "level": level, "rows": rows,
           "bunny_build_seconds": bunny_build_seconds(level)}
    write_report(args.out, "operations-quick" if args.quick else "operations", doc, report(doc))


if __name__ == "__main__":
    main()
