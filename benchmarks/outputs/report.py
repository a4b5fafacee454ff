"""``docs/benchmarks/outputs.md`` from the benchmark's JSON document."""

from __future__ import annotations

from pathlib import Path

METHOD = """\
## Method, and why

*ADF to Mesh* fills the ADF's narrow band (|field − iso| < 3 finest cells, plus both ends of every
lattice edge across which the sign flips) on its finest lattice — pure numpy, each lattice point
evaluated once from the leaf that owns it, stored samples used as they are — copies it into an
OpenVDB float grid (Blender's own OpenVDB Python module, no new dependency) and meshes it with
OpenVDB's `volumeToMesh` at an *adaptivity*; quads are split along their shorter diagonal.

* **No cracks by construction.** The mesher sees one uniform grid, so leaves of different levels
  cannot leave gaps: the usual difficulty of contouring an adaptive octree (dual contouring needs
  crack-free face/edge procedures across level changes) does not arise. A dual-contouring mesher on
  the octree itself would need those procedures in Python; we did not build one.
* **Adaptive anyway.** OpenVDB's adaptivity merges voxels in flat regions, so the output is not the
  dense voxel mesh the band came from. The default, 0.1, is the largest adaptivity tried whose
  *largest* input-to-output distance stays under 1.5 finest cells on both meshes (tables below:
  about 10–16× fewer triangles than at 0; at 0.3 the largest distance reaches about 1.8 cells, while
  the 99.5% figure still holds).
* **Open scans close.** The ADF's sign comes from the generalized winding number, so its zero level
  caps the scan's holes; there |d| (the distance to the hole's rim) stays large on both sides of the
  sign flip, and a band of |d| < 3 cells alone would have a hole exactly at the cap. Keeping both
  ends of each sign-flip edge (values clamp to the background) closes it: the cap sits half-way.
* **One code path for the mesh and the .vdb**, and the CLI works outside Blender: the bpy wheel's
  bundled `openvdb` module is loaded from its file (`adf_addon/export/openvdb_module.py`), with the
  venv's numpy.
* **The band is small.** Its points are the grid's active voxels (tables below: 3.7–4.5% of the
  level-8 lattice, filled in about a second); filling the whole 257³ lattice through the CPU
  sampler instead would evaluate 22–27× more points for the same mesh.
* scikit-image's marching cubes would need a dense grid (or hand-written block logic) and is not
  adaptive; it would also be a new dependency. Not used.

Distances are exact point-to-triangle (libigl AABB) between points sampled uniformly by area.
*In → out*: input samples to the output; *out → in*: output samples to the input, **caps over the
input's holes apart** — an output point is on a cap when its closest input point lies on the input's
open boundary (coincident vertices merged first, so Spot's UV seams are not holes).
"""


def _pct(x):
    return "-" if x is None else f"{100 * x:.2f}%"


def _f(x, digits=3):
    return "-" if x is None else f"{x:.{digits}g}"


def _yes(x):
    return "yes" if x else "**no**"


def _method_rows(row):
    out = []
    for r in row["ours"]:
        out.append((f"ADF to Mesh, adaptivity {r['adaptivity']:g}", r))
    for key, label in (("voxel_remesh", "Voxel Remesh"), ("sdf_grid_to_mesh", "Mesh to SDF Grid → Grid to Mesh")):
        out.append((f"Blender {label}", row["blender"][key]))
    return out


def _table(row) -> list[str]:
    lines = [
        "| method | seconds | triangles | watertight | manifold | in → out ≤ 1.5 cells | out → in ≤ 1.5 cells"
        " (caps apart) | in → out p99 / max (cells) | out → in p99 / max (cells) | cap area |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, r in _method_rows(row):
        io, oi = r.get("in_to_out"), r.get("out_to_in")
        lines.append(
            f"| {label} | {_f(r['seconds'])} | {r['triangles']:,} | {_yes(r['watertight'])} | {_yes(r['manifold'])} | "
            f"{_pct(io and io['within_1.5'])} | {_pct(oi and oi['within_1.5'])} | "
            f"{_f(io and io['p99'])} / {_f(io and io['max'])} | {_f(oi and oi['p99'])} / {_f(oi and oi['max'])} | "
            f"{_pct(oi and oi['cap_fraction'])} |"
        )
    return lines


def _figures(doc) -> list[str]:
    lines = ["| figure | bar | measured | met |", "|---|---|---|---|"]
    rows = {r["mesh"]: r for r in doc["rows"]}
    level = doc["plan"]["level"]

    def default(r):
        return r["ours"][min(1, len(r["ours"]) - 1)]

    for name in ("bunny", "spot"):
        r = rows.get(name)
        if r is None:
            continue
        o = default(r)
        ok = o["watertight"] and o["manifold"]
        lines.append(f"| {name} L{level}, iso 0 (adaptivity {o['adaptivity']:g}): watertight, manifold | both | "
                     f"{o['watertight']}, {o['manifold']} | {_yes(ok)} |")
        v = o["in_to_out"]["within_1.5"]
        lines.append(f"| {name}: input samples within 1.5 cells of the output | ≥ 99.5% | {_pct(v)} | "
                     f"{_yes(v >= 0.995)} |")
        v = o["out_to_in"]["within_1.5"]
        lines.append(f"| {name}: output area within 1.5 cells of the input, caps apart | ≥ 98% | {_pct(v)} "
                     f"(caps {_pct(o['out_to_in']['cap_fraction'])}) | {_yes(v >= 0.98)} |")
        if name == "spot":
            vr = r["blender"]["voxel_remesh"]["triangles"]
            lines.append(f"| spot: triangles ≤ Voxel Remesh's at the same voxel size | ≤ {vr:,} | "
                         f"{o['triangles']:,} "
                         f"(adaptivity 0: {r['ours'][0]['triangles']:,}) | {_yes(o['triangles'] <= vr)} |")
        for s in r["shells"]:
            within = s["within_0.5"]
            lines.append(f"| {name}: iso {s['iso_cells']:+g} cells: shell at that distance ± 0.5 cell (vertices, caps"
                         f" apart) | ≥ 99% of vertices | {_pct(within)} (median deviation {_f(s['p50'])} cells) | "
                         f"{_yes(within >= 0.99)} |")
        w = r["vdb"]["level0_vertices_within_1_voxel"]
        lines.append(f"| {name}: .vdb read back, level-0 polygons within 1 voxel of the input (caps apart) | ≥ 99% | "
                     f"{_pct(w['within'])} | {_yes(w['within'] >= 0.99)} |")
        b = r["blender"]["our_volume"]
        e = b["volume_to_mesh_bounds_error_voxels"]
        lines.append(f"| {name}: as a Blender Volume (Volume to Mesh), bounds vs the mesh's | ≤ 1 voxel | "
                     f"{_f(e)} voxel | {_yes(e is not None and e <= 1.0)} |")
    return lines


def write_report(doc: dict, path: Path) -> None:
    la = doc["load_average"]
    v = doc["versions"]
    lines = [
        "# Outputs: ADF → mesh, ADF → OpenVDB, against Blender's remeshers",
        "",
        "Generated by `python -m benchmarks.outputs` (`--quick` for the test suite's small run). "
        f"Git {doc['git']}; {doc['machine']['cpus']} CPUs ({doc['machine']['platform']}); load average "
        f"{la['before'][0]:.2f} before, {la['after'][0]:.2f} after (the machine is shared with other jobs: seconds are "
        "noisy, compare them only as ratios within one table, and read small ratios as rough); "
        f"Blender (bpy) {v.get('bpy')}, OpenVDB {v.get('openvdb')}, numpy {v.get('numpy')}, "
        f"libigl {v.get('libigl')}, trimesh {v.get('trimesh')}. Seconds are medians of {doc['plan']['repeats']} "
        "runs (Blender: best of as many re-evaluations), meshing only (the ADF is built once, its time listed apart); "
        f"distances from {doc['plan']['samples']:,} samples each way.",
        "",
        "## The issue's figures",
        "",
        *_figures(doc),
        "",
    ]
    for row in doc["rows"]:
        lines += [
            f"## {row['mesh']} ({row['input_triangles']:,} triangles), level-{row['level']} surface ADF",
            "",
            f"Voxel size = finest cell = {row['voxel_size']:.6g}; the ADF took {row['build_seconds']:.1f} s to build "
            f"and stores {row['adf_bytes']:,} bytes. Every method below runs at that voxel size.",
            "",
            *_table(row),
            "",
            f"ADF to Mesh at the default adaptivity took {row['speed_ratio_vs_voxel_remesh']:.2f}× the time of Voxel "
            "Remesh in the same run (Voxel Remesh starts from the mesh; ours from the built ADF).",
            "",
            "Offset shells (adaptivity as the default): deviation of the shell's vertices from the wanted distance "
            "to the input, in cells.",
            "",
            "| iso | triangles | watertight | manifold | within ± 0.5 cell | median | p99 | max | cap vertices |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for s in row["shells"]:
            lines.append(f"| {s['iso_cells']:+g} cells | {s['triangles']:,} | {_yes(s['watertight'])} | "
                         f"{_yes(s['manifold'])} | {_pct(s['within_0.5'])} | {_f(s['p50'])} | {_f(s['p99'])} | "
                         f"{_f(s['max'])} | {_pct(s['cap_fraction'])} |")
        d, b = row["vdb"], row["blender"]["our_volume"]
        grown = b["bound_box_grown_voxels"]
        lines += [
            "",
            "OpenVDB export (half-width 3):",
            "",
            "| seconds | .vdb bytes | ADF bytes | .vdb / ADF | active voxels (of the lattice) |"
            " level-0 vertices within 1 voxel |"
            " Blender Volume loads | Volume to Mesh bounds error |"
            " Volume bound box beyond the mesh (voxels, min / max side) |",
            "|---|---|---|---|---|---|---|---|---|",
            f"| {_f(d['seconds'])} | {d['bytes']:,} | {row['adf_bytes']:,} | {d['bytes_over_adf']:.2f} | "
            f"{d['active_voxels']:,} ({_pct(d['active_voxels'] / ((1 << row['level']) + 1) ** 3)}) | "
            f"{_pct(d['level0_vertices_within_1_voxel']['within'])} | "
            f"{_yes(b['loaded'])} ({', '.join(b['grids'])}) | {_f(b['volume_to_mesh_bounds_error_voxels'])} voxel | "
            f"{', '.join(f'{x:.1f}' for x in grown[0])} / {', '.join(f'{x:.1f}' for x in grown[1])} |",
            "",
        ]
        for pic in row.get("pictures", []):
            what = ("section through the offset shells" if "shells" in pic
                    else "input, ours, Voxel Remesh, Mesh to SDF Grid")
            lines += [f"![{row['mesh']}: {what}]({pic})", ""]
    if doc.get("scaling"):
        sc = doc["scaling"]
        lines += [
            f"## Scaling with the max level ({sc['mesh']}, default adaptivity)",
            "",
            "| level | leaves | band points | band seconds | ADF to Mesh seconds (band included) | triangles |"
            " watertight | manifold |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in sc["rows"]:
            lines.append(f"| {r['level']} | {r['leaves']:,} | {r['band_points']:,} | {_f(r['band_seconds'])} | "
                         f"{_f(r['mesh_seconds'])} | {r['triangles']:,} | {_yes(r['watertight'])} | "
                         f"{_yes(r['manifold'])} |")
        lines += ["", "The band grows with the surface area in finest cells (about 4× per level), and so does "
                  "the time.", ""]
    lines += [METHOD, NOTES]
    Path(path).write_text("\n".join(lines))


NOTES = """\
## Notes

* **Alignment.** Voxel `ijk` of the grid holds the ADF's value at lattice point `ijk` and the grid's
  transform maps it to that point's position: OpenVDB samples sit at voxel centres, so the grid's
  zero level is the ADF's with no half-voxel shift. Checked in the tests: the voxel values read back
  with `openvdb` equal the stored samples; the file's level-0 polygons lie on the input (table
  above); Blender 5.0's Volume to Mesh on the Volume object gives the very vertices OpenVDB gives
  for the file (< 0.001 voxel, `tests/blender/cases_export.py::case_export_vdb_volume`), and so do
  its grid nodes *Get Named Grid → Grid to Mesh*, whose *Sample Grid* returns the ADF's own values
  there (median difference < 0.001 voxel, `case_export_vdb_grid_nodes`).
  **Blender 4.5 is different**: it reads voxel values as cell centres, and its Volume to Mesh of the
  same file comes out moved by exactly (+½, +½, +½) voxel (measured with bpy 4.5.17: to 1e-6 voxel;
  5.0.1: no shift). The file stays exact for every reader; on Blender < 5.0 the Volume object the add-on
  adds sits half a voxel back along the source's axes, so in Blender too the Volume's level 0 is the
  ADF's (the same case passes on 4.5.17 and 5.0.1).
* **The Volume object's bounding box** is Blender's box of the grid's 8³-voxel leaf nodes that hold
  the band, so it extends beyond the mesh by the band (3 voxels) plus up to one leaf node; what
  matches the mesh within one voxel is the volume's level 0 (Volume to Mesh), as the table shows.
* **Caps.** On the bunny, the output's caps over the base's holes are reported apart (their
  distance to the input is the distance to the hole's rim, by nature several cells); Blender's
  remeshers have no inside for an open scan, which is why they lose most of it.
"""
