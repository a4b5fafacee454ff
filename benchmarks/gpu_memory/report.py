"""``docs/benchmarks/gpu-memory.md`` from the JSON of :mod:`.benchmark`."""

from __future__ import annotations

import statistics

MiB = 2**20
NAMES = {"hash": "hash (seed; stored before)", "grid": "grid", "brick": "brick, 16-bit (default)",
         "brick-f32": "brick, float32"}


def _g(x, digits: int = 3) -> str:
    return "–" if x is None else f"{x:.{digits}g}"


def _figures(data: dict) -> list[str]:
    """The issue's figures (issue 15, GPU memory), from this run."""
    out = ["## The figures", ""]
    bunny = next((r for r in data["meshes"] if r["name"] == "bunny"), None)
    if bunny:
        f = bunny["frames"]["brick"]
        ratio = statistics.median(v["ratio_to_grid"] for v in f.values())
        out.append(f"- Level-{bunny['max_level']} surface bunny, default layout without normals:"
                   f" **{bunny['bytes']['brick']['per_leaf']:.1f} B/leaf** (bar ≤ 28; `grid` and `hash`:"
                   f" {bunny['bytes']['grid']['per_leaf']:.1f}); frames **{ratio:.2f}×** `grid`'s (median over views;"
                   " bar: no slower"
                   + (f"; the oblique view {f['oblique']['ratio_to_grid']:.2f}×" if "oblique" in f else "") + ").")
    at8 = [p for p in data.get("peers", []) if p["level"] == 8]
    if at8:
        out.append("- At equal band error, level 8, the stored layout against OpenVDB's in-memory grid (bar ≤ 0.5 on"
                   " every shared mesh): " + ", ".join(f"{p['mesh']} **{p['default_bytes'] / p['openvdb_bytes']:.3f}×**"
                                                       for p in at8) + "; other levels in the table below.")
    blend = {(b["layout"], b.get("scene", "copies")): b for b in data.get("blend", [])}
    if ("hash", "copies") in blend and ("brick", "copies") in blend:
        h, b = blend["hash", "copies"], blend["brick", "copies"]
        whole = blend.get(("brick+samples", "copies"))
        out.append(f"- {b['objects']} level-{b['level']} ADFs in one .blend: compressed {h['compressed_mib']:.1f} MiB"
                   f" with the packs stored before (`hash`)"
                   + (f", {whole['compressed_mib']:.1f} MiB with every brick texture stored" if whole else "")
                   + f" → **{b['compressed_mib']:.1f} MiB** (bar ≤ 25); uncompressed {h['file_mib']:.1f}"
                   + (f" → {whole['file_mib']:.1f}" if whole else "") + f" → {b['file_mib']:.1f} MiB;"
                   f" reopened and drawn pixel-identically from the stored packs:"
                   f" {b['reopened_identical'] and b['packed_at_draw_after_reopen'] == 0}"
                   + (f"; open to first frame {whole['reopen_draw_seconds']:.1f} → {b['reopen_draw_seconds']:.1f} s"
                      " (the sample textures made again from the ADF)" if whole and "reopen_draw_seconds" in b else "")
                   + ".")
        d, dw = blend.get(("brick", "distinct")), blend.get(("brick+samples", "distinct"))
        if d and dw:
            out.append(f"- The same scene with every mesh scaled differently (no ADF repeats another, so the compressor"
                       f" cannot store copies as references): compressed {dw['compressed_mib']:.1f} →"
                       f" **{d['compressed_mib']:.1f} MiB**, uncompressed {dw['file_mib']:.1f} →"
                       f" {d['file_mib']:.1f} MiB.")
    return [line for line in out if line] + [""]


def _normals(n: dict | None) -> list[str]:
    if not n:
        return []
    lines = [
        "## Smooth normals: `rgb8` (grid) against `oct16` (brick)",
        "",
        f"`python -m benchmarks.gpu_memory.normals`: {n['mesh'].split('/')[-1]} level {n['level']} surface"
        f" ({n['leaves']:,} leaves), the normals view with smooth normals at {n['pixels']}², {n['rounds']} rounds"
        f" round-robin (load average {', '.join(f'{x:.1f}' for x in n['load_average'])}); angle against the"
        " `float` normals (`hash` layout) at pixels both hit, read from the 8-bit picture (so ±0.3° of it is the"
        " picture's own rounding).",
        "",
        "| layout + normals | normal B/leaf | total B/leaf | view | frame ratio to grid-rgb8 |"
        " angle mean / p99 / max (°) |",
        "|---|---|---|---|---|---|",
    ]
    for k, f in n["fields"].items():
        for v, x in f["views"].items():
            a = x["angle_deg_vs_float"] or {}
            lines.append(f"| {k} | {f['normal_bytes_per_leaf']:.1f} | {f['bytes_per_leaf']:.1f} | {v} |"
                         f" {x['ratio_to_grid']:.3f} | {_g(a.get('mean'))} / {_g(a.get('p99'))} / {_g(a.get('max'))} |")
    return lines + [""]


def write_report(data: dict, normals: dict | None = None) -> str:
    m = data["machine"]
    gl = m.get("gl") or {}
    plan = data["plan"]
    grid16 = sum(1 for mesh in data["meshes"] if mesh["bricks"].get("brick_grid_bits") == 16)
    lines = [
        "# GPU memory: shared samples, 16-bit bricks, octahedral normals",
        "",
        f"Generated {data['generated']} by `{data['command']}` at git `{data['git']}` on {m.get('platform', '?')}"
        f" ({m.get('cpus', '?')} CPUs; load average {', '.join(f'{x:.1f}' for x in data['load_average_at_start'])}"
        f" at the start, {', '.join(f'{x:.1f}' for x in data['load_average_at_end'])} at the end), GL renderer"
        f" **{gl.get('renderer', '?')}** ({gl.get('version', '?')}); {data['wall_seconds'] / 60:.1f} min.",
        "",
        "No real GPU: frame times are Mesa llvmpipe on a shared CPU (heavily loaded during this run, see the load"
        " averages; single views vary by ±20%). They are compared only as ratios, every"
        f" layout drawn round-robin in one process ({plan['rounds']} rounds × {len(plan['views'])} views,"
        f" {plan['pixels']}², the ratio is the median over rounds of the per-round ratio to `grid`).",
        "",
        "The layout (`docs/gpu-layout.md`, `adf_addon/gpu/bricks.py`): a level-(L−2) index grid (one exact"
        " integer per cell: a coarse leaf or a brick; R16, 2 B per cell, wherever bricks + coarse leaves ≤ 65,535,"
        f" else R32F: {grid16} of the {len(data['meshes'])} level-{plan['level']} surface ADFs below are 16-bit);"
        " for every cell with deeper leaves (a **brick**) its samples"
        " in **cubes** of 3³ lattice points (R16 unorm: 2 B per point): one cube with the corners of its level-(L−1)"
        " leaf children, one per interior child with the corners of its level-L leaves. Every corner of every leaf"
        " is a cube point, so leaves need no corner copies and no index; a header per brick (RGBA32F: range, child"
        " mask, first cube). Coarse leaves (level ≤ L−2) keep 8 corners each, 16-bit relative to their own range."
        " No hash, two fetches to find a leaf. The stored pack in a .blend leaves out the cubes and coarse"
        " corners (they are the ADF's samples again) and makes them from the stored ADF on load.",
        "",
        *_figures(data),
        f"## Layouts, level-{plan['level']} surface ADFs",
        "",
        "| mesh | leaves | layout | GPU B/leaf | MiB | with normals B/leaf | frame ratio to grid (median of views) |"
        " IoU vs grid (min) | hit distance vs grid, max (cells) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in data["meshes"]:
        for key, b in row["bytes"].items():
            f = row["frames"][key]
            ratio = statistics.median(v["ratio_to_grid"] for v in f.values())
            iou = min(v["vs_grid"]["iou"] for v in f.values())
            gap = max(v["vs_grid"]["hit_distance_max_cells"] for v in f.values())
            lines.append(
                f"| {row['name']} | {row['leaves']:,} | {NAMES.get(key, key)} | {b['per_leaf']:.1f} |"
                f" {b['textures']['total'] / MiB:.2f} | {b['with_normals_per_leaf']:.1f} | {ratio:.3f} |"
                f" {iou:.5f} | {gap:.3g} |")
    lines += [
        "",
        "Normals: `hash`/`grid` carry `rgb8` (8 × 24 bit per leaf in 2 RGBA32F texels, 32 B/leaf); the brick layout"
        " octahedral 2 × 8 bits (`oct16`) per cube point in an R16 atlas parallel to the samples.",
        "",
        "Frames per view (ms, mean iterations per hit pixel, capped pixels) — the brick layout must not change"
        " the march, only the fetches:",
        "",
        "| mesh | view | " + " | ".join(NAMES.get(k, k) + " ms" for k in data["meshes"][0]["frames"])
        + " | its (brick / grid) | capped (brick / grid) |",
        "|---|---|" + "---|" * (len(data["meshes"][0]["frames"]) + 2),
    ]
    for row in data["meshes"]:
        f = row["frames"]
        for v in f["grid"]:
            lines.append(
                f"| {row['name']} | {v} | " + " | ".join(f"{1e3 * f[k][v]['frame_seconds']:.1f}" for k in f)
                + f" | {f['brick'][v]['mean_iterations']:.2f} / {f['grid'][v]['mean_iterations']:.2f}"
                f" | {f['brick'][v]['capped_pixels']} / {f['grid'][v]['capped_pixels']} |")
    lines += [
        "",
        "## Error of the 16-bit samples",
        "",
        "A brick stores `q = round((d − lo) / range · 65535)`; the shader reads `lo + range · q / 65535`. A corner"
        " is off by at most half a step, `range / 131070`, plus float32 rounding (`query_model.corner_error_bound`,"
        " what the conformance tests allow on top of their 1e-5 finest cell). A brick spans 4 finest cells, so"
        " where the field is 1-Lipschitz `range ≤ 4√3` cells and the bound is ≤ 5.3e-5 finest cell; an open"
        " mesh's sign flip can double a brick's range. Measured at random and leaf-boundary points against the"
        " same ADF with float32 bricks:",
        "",
        "| mesh | points | max error (finest cells) | p99 | max within 2 cells of the surface | derived bound, max |"
        " within the bound | tracer ε (cells) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in data["meshes"]:
        e = row["error"]
        lines.append(f"| {row['name']} | {e['points']:,} | {_g(e['max_cells'])} | {_g(e['p99_cells'])} |"
                     f" {_g(e['near_surface_max_cells'])} | {_g(e['bound_max_cells'])} | {e['within_bound']} |"
                     f" {_g(row['eps_cells'])} |")
    lines += ["", "The hit tolerance ε is 0.05 finest cell and the build thresholds are ≥ 1e-4 of the mesh size:"
              " the quantisation is 3 orders of magnitude below both. `values='float32'` keeps exact samples"
              " (the `brick-f32` rows) where a budget demands it, at 4 instead of 2 B per lattice point.", ""]
    if data.get("peers"):
        lines += [
            "## Against OpenVDB at equal band error",
            "",
            "The trade-off sweep's peer rows (`docs/benchmarks/tradeoff.json`, Blender 5.0 *Mesh to SDF Grid*, its"
            " `file_mem_bytes`): *report pick* is the trade-off report's choice (our cheapest *stored* ADF whose"
            " band max error is at most that of exact samples at the grid's voxel size), priced in the old `grid`"
            " layout and in the brick layout (from its octree counts, `gpu.bricks.layout_bytes`, which equals the"
            " packer's bytes); *cheapest brick* is the ADF among the same sweep's rows meeting that error with the"
            " fewest brick-layout bytes. *Stored (auto)*: what the add-on keeps, `brick` unless `grid` is smaller.",
            "",
            "| mesh | L | OpenVDB MiB | report pick | grid MiB (× OpenVDB) | brick MiB (× OpenVDB) | stored (auto) ×"
            " OpenVDB | cheapest brick | its MiB (× OpenVDB) |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for p in data["peers"]:
            v = p["openvdb_bytes"]
            lines.append(
                f"| {p['mesh']} | {p['level']} | {v / MiB:.2f} | {p['report_pick']} | {p['grid_bytes'] / MiB:.2f}"
                f" ({p['grid_bytes'] / v:.2f}) | {p['brick_bytes'] / MiB:.2f} ({p['brick_bytes'] / v:.2f}) |"
                f" {p['default_layout']} {p['default_bytes'] / v:.2f} |"
                f" {p['cheapest_brick']} | {p['cheapest_brick_bytes'] / MiB:.2f}"
                f" ({p['cheapest_brick_bytes'] / v:.2f}) |")
        at8 = [p for p in data["peers"] if p["level"] == 8]
        if at8:
            lines += ["", "At level 8 (the issue's figure): " + ", ".join(
                f"{p['mesh']} {p['brick_bytes'] / p['openvdb_bytes']:.2f}×"
                f" (was {p['grid_bytes'] / p['openvdb_bytes']:.2f}×)"
                for p in at8) + ".", ""]
    lines += _normals(normals)
    if data.get("blend"):
        lines += [
            "## The stored pack: a .blend of many ADFs",
            "",
            "20 Suzannes and 20 UV spheres (Blender's primitives, default build settings), one *Build ADF* over all"
            " objects, the packs stored in the layout of the row; saved uncompressed (Blender's default) and as a"
            " compressed copy (*Compress*; the issue's 61 MiB is that figure for the `hash` packs), the"
            " uncompressed file reopened and drawn again by the overlay (`benchmarks/gpu_memory/blend_size.py`, bpy)."
            " `brick+samples` stores every brick texture (pack version 3, preference *Store Quantised Samples*);"
            " `brick` (the default, version 4) leaves out the 16-bit cubes and coarse-leaf corners, which are the"
            " ADF's samples again, and makes them from the stored ADF when the file is opened (*open → frame*: from"
            " `open_mainfile` to the first overlay frame of all objects). *copies*: the issue's scene (20 copies of one"
            " Suzanne, 20 of one sphere, which a compressor may store as references to the first); *distinct*: every"
            " mesh scaled a little differently, so no two ADFs are alike.",
            "",
            "| layout stored | scene | objects | level | leaves | .blend MiB | compressed .blend MiB |"
            " stored ADF arrays MiB | stored packs MiB | build s | open → frame s |"
            " reopened draws identical, from the stored packs |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for b in data["blend"]:
            reopen = f"{b['reopen_draw_seconds']:.2f}" if "reopen_draw_seconds" in b else "—"
            lines.append(
                f"| {b['layout']} | {b.get('scene', 'copies')} | {b['objects']} | {b['level']} | {b['leaves']:,} |"
                f" {b['file_mib']:.1f} | {b['compressed_mib']:.1f} |"
                f" {b['stored']['adf_arrays'] / MiB:.1f} | {b['stored']['packs'] / MiB:.1f} |"
                f" {b['build_seconds']:.1f} | {reopen} |"
                f" {b['reopened_identical'] and b['packed_at_draw_after_reopen'] == 0}"
                f" ({', '.join(b['reopened_sources'])}) |")
        lines.append("")
    return "\n".join(lines) + "\n"
