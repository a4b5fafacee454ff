"""``docs/benchmarks/tradeoff.md`` from the rows of ``benchmarks.tradeoff``."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

from . import analysis as ta
from .run_one import SMOOTH_MAX_LEAVES


def _g(x, digits: int = 3) -> str:
    if x is None:
        return "–"
    if isinstance(x, int):
        return str(x)
    return f"{x:.{digits}g}"


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.3g}%"


def _ms(s) -> str:
    return "–" if s is None else f"{1e3 * s:.1f}"


def _header(data: dict) -> list[str]:
    plan, m = data["plan"], data["machine"]
    gl = m.get("gl") or {}
    versions = ", ".join(f"{k} {v}" for k, v in data["versions"].items())
    skipped = Counter(s["reason"].split(" (")[0].split(" after")[0] if "predicted" not in s["reason"]
                      else "predicted over the cap" for s in data["skipped"])
    dups = sum(1 for r in data["rows"] if "duplicate_of" in r)
    lines = [
        "# Speed / accuracy trade-off: which ADF settings to pick",
        "",
        f"Generated {data['generated']} by `{data['command']}` at git `{data['git']}` on {m['platform']}"
        f" ({m['cpus']} CPUs; load average at the end {', '.join(f'{x:.1f}' for x in m['load_average_at_end'])}),"
        f" GL renderer **{gl.get('renderer', '?')}** ({gl.get('version', '?')}). Versions: {versions}."
        f" The whole sweep took **{data['wall_seconds'] / 60:.1f} min**"
        + ("" if data.get("complete", True) else " (**incomplete**: the JSON was written mid-sweep)") + ".",
        "",
        "No real GPU was available to this run: every frame time is Mesa's llvmpipe, i.e. the CPU rasterising"
        " fragments. Use frame times as *relative* numbers (kinds, layouts, the dense grid) and the iteration and"
        " probe counts, which do not depend on the hardware, as the absolute ones.",
        "",
        "## What was measured",
        "",
        f"- Meshes: {', '.join(plan['meshes'])} (the real ones read in place from `../shared/meshes`; the"
        " generated ones from `benchmarks/tradeoff/shapes.py`: icosphere, torus, a tilted 1 x 1 x 0.02 plate,"
        " a 64-sided cylinder). *size* = the mesh's largest bounding-box extent.",
        f"- Kinds {', '.join(plan['kinds'])} × max level {plan['levels'][0]}..{plan['levels'][-1]} × error"
        f" threshold {', '.join(f'{e:g}' for e in plan['relative_errors'])} × size. Each configuration is built"
        " and measured in a fresh process (`benchmarks/tradeoff/run_one.py`): build seconds per phase, peak RSS of"
        " the build, stored bytes per array, GPU bytes per texture.",
        f"- Errors at {plan['points']:,} fresh random points against the exact signed distance: **band** (within two"
        " finest cells of the surface, `core.stats.measure_error`), **box** (the whole cube), **surface** (points"
        " on the mesh itself, so comparable across levels) and, for surface ADFs, the largest |e|/|d| off the"
        " surface cells.",
        f"- Images: {plan['pixels']}² frames from three views (front, top, iso; framing the mesh's bounding box),"
        " sphere-traced by `adf_addon.gl.renderer.TraceRenderer` and compared with the mesh rasterised by"
        " `adf_addon.gl.mesh_raster` with the same camera: silhouette IoU, depth error, normal-angle error of the"
        " gradient and of the smooth normals (against the mesh's interpolated vertex normal; face-normal angles"
        " are in the JSON). Trace cost: mean iterations of hit rays, p99 / max over traced rays, capped rays,"
        " probes per query, frame time (median of 3 finish()-bracketed draws, mean over views).",
        "- Memory on the plots and in the tables is the **GPU memory of the preview**: the recommended `grid`"
        " layout's textures without the optional smooth-normal texture (which adds 32 B per leaf). *Stored* is what"
        " a saved ADF holds (1 B per leaf + 4 B per sample).",
        "- Peers on the same meshes in the same run: a dense float32 grid of the finest resolution (exact distance"
        " at all (2^L+1)^3 points, traced by the *same* trace shader through a drop-in dense `adf_query.glsl`:"
        " `benchmarks/tradeoff/dense.py`), and Blender's Mesh to SDF Grid at the same voxel size"
        " (`benchmarks/tradeoff/blender.py`).",
        "",
        "Budget rules that keep the sweep finite (`benchmarks/tradeoff/sweep.py`):"
        f" global ADFs stop at level {plan['global_max_level']} (they refine the whole cube: at level 7 a build"
        " takes 10-50 s and up to 2M leaves here, and pilot runs never saw them on the Pareto front);"
        f" Blender runs at levels {', '.join(map(str, plan['blender_levels']))} (at 1024 voxels its four"
        " evaluations take ~45 s per mesh); a build predicted (previous level's leaves × its leaf growth) to exceed"
        f" {plan['max_leaves'] / 1e6:g}M leaves (~15 s of build here; a count, so what runs does not depend on the"
        " machine's load) is skipped with the deeper levels of its series, a run over"
        f" {plan['run_timeout_s']:.0f} s is killed; the dense grid stops where its exact queries would exceed"
        f" {plan['dense_cap_s']:.0f} s (queries/s measured at the level before) or {plan['dense_max_bytes'] >> 20} MiB;"
        f" smooth normals are packed and measured up to {SMOOTH_MAX_LEAVES // 1000}k leaves (their packing costs"
        " ~20 µs per leaf here)."
        f" {dups} configurations provably build the same ADF as a coarser threshold (no cell's estimate lies"
        " between the two thresholds) and were copied rather than rebuilt. Skipped: "
        + (", ".join(f"{n} × {reason}" for reason, n in skipped.most_common()) or "none")
        + " (listed at the end).",
        "",
    ]
    return lines


def _findings(data: dict) -> list[str]:
    """A few sentences computed from the rows: the seed's claims and the peers at equal error."""
    rows = data["rows"]
    cells, its = ta.all_ratios(rows, "cells"), ta.all_ratios(rows, "iterations")
    frame = ta.all_ratios(rows, "trace")
    dense_ratio, vdb_ratio = {}, []
    for d in data["dense"]:
        ours = ta.cheapest_meeting(ta.of(rows, name=d["name"]), ta.band_max(d))
        if ours:
            dense_ratio.setdefault(d["max_level"], []).append(
                (d["bytes_total"] / ta.gpu_bytes(ours), d["bytes_total"] / ours["bytes_total"]))
    for p in data["blender"]:
        err, _ = ta.peer_error(data, p["name"], p["level"])
        ours = ta.equal_error_adf(rows, p["name"], err) if err is not None else None
        if ours and p.get("grid_mem_bytes") and p.get("value_bytes"):
            vdb_ratio.append((p["grid_mem_bytes"] / ours["bytes_resident"], p["value_bytes"] / ours["bytes_total"],
                              ta.gpu_bytes(ours) / p["grid_mem_bytes"],
                              ta.default_gpu_bytes(ours) / p["grid_mem_bytes"]))
    rel_rows = [r for r in ta.measured(rows) if r["kind"] == "surface" and r["error"].get("relative_max") is not None]
    rel = [r["error"]["relative_max"] for r in rel_rows]
    by_level = {}
    for r in rel_rows:
        by_level.setdefault(r["max_level"], []).append(r["error"]["relative_max"] <= 0.1)
    lines = ["## Findings", ""]
    if cells:
        lines.append(f"- Surface ADFs have **{cells['median']:.2f}×** the cells of boundary ADFs (median over"
                     f" matching configurations; {cells['min']:.2f}–{cells['max']:.2f}); the seed says ~1.25×.")
    if its:
        lines.append(f"- They take **{its['median']:.2f}×** the sphere-tracing iterations (their 0.9 safety step;"
                     f" {its['min']:.2f}–{its['max']:.2f}); frame time on llvmpipe {frame['median']:.2f}×"
                     " (noisy on this loaded CPU); the seed says ~1.15× slower.")
    if rel:
        r = ta.summary(rel)
        stopped = [r["error"]["relative_max_at_max_level"] for r in rel_rows
                   if r["error"].get("relative_max_at_max_level") is not None]
        lines.append(f"- The seed bounds a surface ADF's error off the surface cells by 10% of |d|. Where the rule"
                     f" decided (non-crossing leaves coarser than the max level) the largest |e|/|d| is"
                     f" {r['median']:.3g} (median; {r['min']:.2g}–{r['max']:.2g}), within 0.1 in"
                     f" {sum(x <= 0.1 for x in rel)}/{len(rel)} configurations and within 0.11 in"
                     f" {sum(x <= 0.11 for x in rel)} (by max level, within 0.1: "
                     + ", ".join(f"L{lv} {sum(v)}/{len(v)}" for lv, v in sorted(by_level.items()))
                     + "; the estimate sees 19 points, so a cell's maximum can exceed it slightly).")
        if stopped:
            t = ta.summary(stopped)
            lines.append(f"- In the non-crossing leaves *of* the max level it is {t['median']:.3g} (median;"
                         f" {t['min']:.2g}–{t['max']:.2g}; over 0.1 in {sum(x > 0.1 for x in stopped)}/{len(stopped)}):"
                         " the rule wanted many of them split and the level ceiling stopped it; every build counts"
                         " them (`surface_stopped_by_max_level`). The 0.9 safety step still rendered every mesh"
                         " (IoU and depth error as boundary ADFs').")
    if dense_ratio:
        per = "; ".join(
            f"L{lv}: {ta.summary([a for a, _ in v])['median']:.2g}× GPU, {ta.summary([b for _, b in v])['median']:.2g}×"
            " stored" for lv, v in sorted(dense_ratio.items()))
        lines.append("- Dense float32 grid / our cheapest ADF of the same band error (median over meshes) — " + per
                     + ". The dense grid grows 8× per level, the ADF 2-4×: coarse dense grids are smaller than an"
                     " ADF's GPU pack (whose index grid alone is 8 B × 8^min(L, 6)), deeper ones soon are not, and"
                     " the dense grid's exact queries pass the time cap at level 7-8 here.")
    if vdb_ratio:
        mem, val = ta.summary([r[0] for r in vdb_ratio]), ta.summary([r[1] for r in vdb_ratio])
        grid, brick = ta.summary([r[2] for r in vdb_ratio]), ta.summary([r[3] for r in vdb_ratio])
        lines.append(f"- Blender's narrow-band OpenVDB grid at the same voxel size, against our cheapest ADF of the"
                     f" same band error: in memory **{mem['median']:.2g}×** our resident ADF (median;"
                     f" {mem['min']:.2g}–{mem['max']:.2g}), its bare voxel values **{val['median']:.2g}×** our"
                     f" stored arrays ({val['min']:.2g}–{val['max']:.2g}). On open meshes its meshed zero level"
                     " keeps only part of the surface (area ratio in its table).")
        lines.append(f"- The preview's GPU memory of that ADF against the OpenVDB grid: {grid['median']:.2g}× in the"
                     f" `grid` layout this sweep measured ({grid['min']:.2g}–{grid['max']:.2g}), {brick['median']:.2g}×"
                     f" in the layout the add-on stores now ({brick['min']:.2g}–{brick['max']:.2g}; `brick`, or `grid`"
                     " where that is smaller; priced from the rows' octree counts, see"
                     " `docs/benchmarks/gpu-memory.md`).")
    return lines + [""]


def _which_settings(data: dict) -> list[str]:
    meshes = ta.names(data)
    lines = [
        "## Which settings should I pick?",
        "",
        "Targets are the **band max error** relative to the mesh size. *Across meshes*: the one setting that meets"
        " the target on the most meshes, the cheapest (median GPU memory) among those. *Per mesh*: the"
        " cheapest measured configuration that meets it. A target no configuration reached lies beyond the"
        " sweep's caps (levels ≤ 10, 1M leaves per build); the model's suggestions in *Model check* say what it"
        " would take.",
        "",
        "| target | kind | max level | threshold × size | meets it on | median GPU MiB | median build s |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, target in ta.TARGETS.items():
        rec = ta.recommendation(data, target)
        if not rec or not rec["met"]:
            lines.append(f"| {label} ({target:g}) | not reached by any measured setting | | | 0/{len(meshes)} | | |")
            continue
        lines.append(
            f"| {label} ({target:g}) | {rec['kind']} | {rec['max_level']} | {rec['relative_error']:g} |"
            f" {len(rec['met'])}/{rec['meshes']} ({rec['measured']} measured) | {rec['median_gpu_mib']:.2f} |"
            f" {rec['median_build_s']:.2f} |"
        )
    lines += ["", "| mesh | " + " | ".join(ta.TARGETS) + " |", "|---|" + "---|" * len(ta.TARGETS)]
    for name in meshes:
        cells = []
        for target in ta.TARGETS.values():
            r = ta.cheapest_meeting(ta.of(data["rows"], name=name), target)
            cells.append("not reached" if r is None else
                         f"{r['kind']} L{r['max_level']} e={r['relative_error']:g}: {ta.gpu_bytes(r) / ta.MiB:.2f} MiB,"
                         f" {r['build_wall_seconds']:.1f} s")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Rules of thumb from the rows below:",
        "",
        "- The max level sets the error floor; the threshold decides how many cells are spent getting there. Once"
        " the band error is level-limited (open scans: their hole rims make the field discontinuous, so the"
        " error falls only ~2× per level), a finer threshold multiplies the cells without lowering the max error.",
        "- Kinds on the Pareto front (band max error vs GPU memory, all meshes): "
        + ", ".join(f"{k} {n}" for k, n in sorted(ta.front_kinds(data).items(), key=lambda kv: -kv[1]))
        + "; the cheapest configuration meeting a target: "
        + ", ".join(f"{k} {n}" for k, n in sorted(ta.cheapest_kinds(data).items(), key=lambda kv: -kv[1]))
        + ". `boundary` usually wins; `surface` and `global` win where a coarse level suffices, because they"
        " also refine the non-crossing cells inside the two-cell band that a boundary ADF leaves coarse."
        " `surface` ADFs buy an error off the surface roughly proportional to |d| (see *Findings*), which iso"
        " offsets or ambient occlusion need; in the images (IoU, depth, normals) both kinds were alike on every"
        " mesh.",
        "- The model `adf_addon.planning.tradeoff_model.suggest(mesh, target_error, max_memory_mb)` makes this choice"
        " per mesh from quick coarse builds; `build --target-error` and the Blender panel's *Target* field call"
        " it (through `planning.target`) for the kind you choose, and name the other kind when it is predicted"
        " cheaper.",
        "",
    ]
    return lines


def _plots(paths: dict) -> list[str]:
    lines = ["## Plots", ""]
    for metric, name in paths.items():
        lines += [f"![band max error vs {ta.METRICS[metric][0]}]({name})", ""]
    return lines


def _seed_claims(data: dict) -> list[str]:
    rows = data["rows"]
    cells, frame = ta.all_ratios(rows, "cells"), ta.all_ratios(rows, "trace")
    frame_hash, its = ta.all_ratios(rows, "trace_hash"), ta.all_ratios(rows, "iterations")

    def s(x):
        return "–" if not x else f"{x['median']:.2f} ({x['min']:.2f}–{x['max']:.2f})"

    lines = [
        "## The seed's two claims: surface vs boundary ADFs",
        "",
        "Ratios surface / boundary over every configuration (mesh, level, threshold) built with both kinds;"
        " median (min–max). The seed says surface ADFs have about **1.25×** the cells and render about"
        " **1.15×** slower.",
        "",
        f"- Cells: **{s(cells)}**.",
        f"- Frame time, `grid` layout: **{s(frame)}**; seed's `hash` layout: **{s(frame_hash)}** (llvmpipe).",
        f"- Mean iterations of hit rays (hardware-independent; surface ADFs step 0.9 d): **{s(its)}**.",
        "",
        "| mesh | pairs | cells | frame (grid) | frame (hash) | iterations |",
        "|---|---|---|---|---|---|",
    ]
    for e in ta.surface_vs_boundary(rows):
        lines.append(f"| {e['name']} | {e['pairs']} | {s(e['cells'])} | {s(e['frame'])} | {s(e['frame_hash'])} |"
                     f" {s(e['iterations'])} |")
    return lines + [""]


def _costs(data: dict) -> list[str]:
    """Where the bytes and the seconds go, for one mid-range configuration per mesh."""
    lines = [
        "## Where the bytes and the seconds go",
        "",
        "One configuration per mesh (boundary ADF, threshold 1e-4 × size, the deepest level built up to 8)."
        " Stored arrays as saved; GPU textures of the `grid` layout (`adf_normals` only where smooth normals"
        " were packed) and of the seed's `hash` layout; build seconds per phase.",
        "",
        "| mesh | L | leaf_level B | sample_value B | grid: adf_hash | adf_leaves | adf_grid | adf_normals |"
        " hash: adf_hash | tree s | queries s | subdivision s | assemble s | peak MB |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in ta.names(data):
        rows = [r for r in ta.measured(ta.of(data["rows"], name=name, kind="boundary", relative_error=1e-4))
                if r["max_level"] <= 8]
        if not rows:
            continue
        r = max(rows, key=lambda r: r["max_level"])
        g, h, sec = r["gpu"]["grid"]["bytes"], r["gpu"]["hash"]["bytes"], r["seconds"]
        normals = g["adf_normals"] if g["adf_normals"] > 16 else "–"
        lines.append(
            f"| {name} | {r['max_level']} | {r['bytes']['leaf_level']} | {r['bytes']['sample_value']} |"
            f" {g['adf_hash']} | {g['adf_leaves']} | {g['adf_grid']} | {normals} | {h['adf_hash']} |"
            f" {sec['distance_tree']:.2f} | {sec['distance_queries']:.2f} | {sec['subdivision']:.2f} |"
            f" {sec['assemble']:.2f} | {r['peak_build_mb']:.0f} |"
        )
    return lines + [""]


def _dense(data: dict) -> list[str]:
    lines = [
        "## Peer: dense float32 grid of the same finest resolution",
        "",
        "Exact distance at all (2^L+1)^3 points; traced by the same shader (8 texel fetches per query, no"
        " index probes). *ADF* is our boundary ADF of the same mesh and level at the finest threshold built.",
        "",
        "| mesh | L | dense MiB | build s | queries/s | band max / size | surface max / size | mean its |"
        " frame ms | ADF GPU MiB | ADF build s | ADF band max / size | ADF mean its | ADF frame ms |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for d in data["dense"]:
        b = ta.of(data["rows"], name=d["name"], kind="boundary", max_level=d["max_level"])
        a = min(b, key=lambda r: r["relative_error"]) if b else None
        lines.append(
            f"| {d['name']} | {d['max_level']} | {d['bytes_total'] / ta.MiB:.2f} | {d['build_wall_seconds']:.2f} |"
            f" {d['queries_per_second']:,.0f} | {_g(ta.band_max(d))} | {_g(d['error']['surface']['max'] / d['extent'])}"
            f" | {d['render']['trace']['mean_iterations']:.1f} | {_ms(ta.frame_seconds(d))} |"
            + (f" {ta.gpu_bytes(a) / ta.MiB:.2f} | {a['build_wall_seconds']:.2f} | {_g(ta.band_max(a))} |"
               f" {a['render']['trace']['mean_iterations']:.1f} | {_ms(ta.frame_seconds(a))} |" if a else
               " – | – | – | – | – |")
        )
    capped = [s for s in data["skipped"] if s.get("kind") == "dense"]
    if capped:
        lines += ["", "Dense grid capped: " + "; ".join(f"{s['name']} L{s['level']}: {s['reason']}" for s in capped)
                  + "."]
    return lines + [""]


def _blender(data: dict) -> list[str]:
    lines = [
        "## Peer: Blender's Mesh to SDF Grid (OpenVDB narrow band, 3 voxels), same voxel size",
        "",
        "Time of Mesh to SDF Grid + Grid to Mesh (best of the repeats), the meshed zero level against the input"
        " (area ratio, Hausdorff / size), the grid's memory: *values* = active voxels × 4 B, *OpenVDB* = its own"
        " in-memory size (whole 8³ leaf nodes with their masks, and the tree). *Ours at equal error*: the"
        " cheapest ADF of the mesh whose band max error is at most that of a grid of exact samples at this voxel"
        " size (the dense grid's where measured, else our boundary ADF at the finest threshold of that level)."
        " Its GPU memory in the `grid` layout this sweep packed, and in the `brick` layout the add-on stores"
        " now (shared 16-bit samples; computed from the row's octree counts, `adf_addon.gpu.bricks.layout_bytes`,"
        " which equals the packer's bytes; measurements in `docs/benchmarks/gpu-memory.md`). The add-on stores"
        " `brick` unless `grid` is smaller (`pack`'s `auto`: deep sparse ADFs, whose level-(L−2) index grid"
        " outweighs the rest); the last column is that layout against OpenVDB.",
        "",
        "| mesh | L | voxel / size | s | SDF only s | area ratio | Hausdorff / size | active voxels | values MiB |"
        " OpenVDB MiB | error / size | ours (kind L e) | ours stored MiB | ours resident MiB | ours GPU MiB (grid) |"
        " ours GPU MiB (brick) | stored layout / OpenVDB |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in data["blender"]:
        extent = next(r["extent"] for r in data["rows"] if r["name"] == p["name"])
        err, _ = ta.peer_error(data, p["name"], p["level"])
        ours = ta.equal_error_adf(data["rows"], p["name"], err) if err is not None else None
        mem = p.get("grid_mem_bytes")
        lines.append(
            f"| {p['name']} | {p['level']} | {_g(p['voxel_size'] / extent)} | {p['seconds']:.2f} |"
            f" {_g(p.get('seconds_sdf_only'))} | {_g(p['area_ratio'])} | {_g(p['hausdorff'] / extent)} |"
            f" {p.get('active_voxels') or '–'} | {_g((p.get('value_bytes') or 0) / ta.MiB)} |"
            f" {_g(mem / ta.MiB) if mem else '–'} | {_g(err / extent if err is not None else None)} |"
            + (f" {ours['kind']} L{ours['max_level']} e={ours['relative_error']:g} |"
               f" {ours['bytes_total'] / ta.MiB:.3g} | {ours['bytes_resident'] / ta.MiB:.3g} |"
               f" {ta.gpu_bytes(ours) / ta.MiB:.3g} | {ta.brick_gpu_bytes(ours) / ta.MiB:.3g} |"
               + (f" {ta.default_gpu_bytes(ours) / mem:.2f} |" if mem else " – |")
               if ours else " – | – | – | – | – | – |")
        )
    return lines + [""]


def _field_peers(data: dict) -> list[str]:
    """Who is faster at the same accuracy: the peers' grids measured like our rows, and our fastest match."""
    rows = data.get("field_peers") or []
    if not rows:
        return []
    lines = [
        "## Who is faster at the same accuracy: Mesh to SDF Grid and OpenVDB's mesh-to-level-set",
        "",
        "Each peer's narrow-band grid (3 voxels each side) at the voxel size of level L, sampled trilinearly"
        " at fresh points within two voxels of the surface and compared with the exact signed distance, as our"
        " rows' band error is (`benchmarks/peers/field_error.py`; same generator and seed). Their errors include"
        " their distances (the node's are approximate) and their signs: both decide inside by OpenVDB's flood"
        " fill, and on open scans a flipped sign near a hole is an error of up to twice the band (the *max*"
        " column; *rms* shows the typical error). *Ours*: the fastest of this sweep's ADFs of the mesh whose band"
        " max error is at most the peer's, timed from the mesh (build wall time plus its distance trees, as"
        " the peers' times include everything); *at equal rms*: the same with the band rms error, which the"
        " peers' few flipped signs weigh less. The node's time is its SDF-only evaluation in Blender; OpenVDB's"
        " the `createLevelSetFromPolygons` call. The build-time plot shows the same points.",
        "",
        "| mesh | L | peer | s | band max / size | band rms / size | grid MiB | ours (kind L e) | ours s |"
        " ours band max / size | ours / peer, time | at equal rms: ours | s | ours / peer, time |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p in rows:
        extent = next(r["extent"] for r in data["rows"] if r["name"] == p["name"])
        band = p["error"]["band"] or {}
        ours = ta.fastest_meeting(data["rows"], p["name"], band["max"]) if band.get("max") is not None else None
        rms = ta.fastest_meeting(data["rows"], p["name"], band["rms"], "rms") if band.get("rms") is not None else None
        mem = p.get("grid_mem_bytes")
        name = "Mesh to SDF Grid" if p["peer"] == "mesh_to_sdf_grid" else "OpenVDB"
        lines.append(
            f"| {p['name']} | {p['level']} | {name} | {_g(p['seconds'])} | {_g((band.get('max') or 0) / extent)} |"
            f" {_g((band.get('rms') or 0) / extent)} | {_g(mem / ta.MiB) if mem else '–'} |"
            + (f" {ours['kind']} L{ours['max_level']} e={ours['relative_error']:g} | {ta.build_seconds(ours):.2f} |"
               f" {_g(ta.band_max(ours))} | {ta.build_seconds(ours) / p['seconds']:.2f} |"
               if ours else " none as accurate | – | – | – |")
            + (f" {rms['kind']} L{rms['max_level']} e={rms['relative_error']:g} | {ta.build_seconds(rms):.2f} |"
               f" {ta.build_seconds(rms) / p['seconds']:.2f} |" if rms else " none as accurate | – | – |")
        )
    return lines + [""]


def _model(data: dict) -> list[str]:
    model = data.get("model")
    if not model:
        return []
    lines = [
        "## Model check: `adf_addon.planning.tradeoff_model`",
        "",
        "The model probes each mesh with boundary ADFs of levels 5 and 6 (threshold 0) and predicts every"
        " measured boundary / surface row above (leaves, resident bytes, band max error), then suggests settings"
        " per target (default memory budget, 2 GiB). *open edges*: edges of one face after welding; open meshes"
        " get the 2-finest-cell error floor of a winding-number cap. *leaves meas/pred*: median (min–max) of"
        " measured over predicted;"
        " *≤ 2× pred bytes*: rows whose resident bytes are within twice the prediction; *err ≤ pred*: rows whose"
        " measured band max (20k points) is at most the predicted error (the model aims at the max over 100k"
        " points, the CLI's default measure, so it is conservative here).",
        "",
        "| mesh | probe s | open edges | rows | leaves meas/pred | ≤ 2× pred bytes | err ≤ pred | "
        + " | ".join(f"suggested for {label}" for label in ta.TARGETS) + " |",
        "|---|---|---|---|---|---|---|" + "---|" * len(ta.TARGETS),
    ]
    for name, m in model.items():
        rows = m["rows"]
        ratio = [r["leaves"] / max(r["predicted_leaves"], 1) for r in rows]
        within = sum(r["bytes_resident"] <= 2 * r["predicted_bytes"] for r in rows)
        err_ok = sum(r["band_max"] <= r["predicted_error"] for r in rows)
        sugg = []
        for label in ta.TARGETS:
            s = m["suggestions"][label]
            sugg.append(f"{s['kind']} L{s['max_level']} e={s['error']:.3g}: {s['predicted_bytes'] / ta.MiB:.1f} MiB"
                        + ("" if s["meets_target"] else " (target not reachable in budget)"))
        spread = ta.summary(ratio)
        leaves = f"{spread['median']:.2f} ({spread['min']:.2f}–{spread['max']:.2f})" if spread else "–"
        lines.append(f"| {name} | {m['probe_seconds']:.1f} | {m.get('open_edges', '–')} | {len(rows)} | {leaves} |"
                     f" {within}/{len(rows)} | {err_ok}/{len(rows)} | " + " | ".join(sugg) + " |")
    return lines + [""]


def _all_rows(data: dict) -> list[str]:
    lines = [
        "## All configurations",
        "",
        "Errors relative to size (band / box: max, rms, p99; surface: max). *dup*: same ADF as the coarser"
        " threshold shown. IoU: mean over views; depth: mean / p99 of the distance between the traced and the"
        " rasterised surface point of a pixel, relative to size (p99 includes pixels where the ADF closes a"
        " scan's hole the raster sees through); normals: mean angle in degrees vs"
        " the vertex normal (gradient / smooth); its: mean (hit rays) / p99 / max; probes per query grid / hash;"
        " frame ms grid / hash.",
        "",
        "| mesh | kind | L | e | leaves | stored KiB | GPU MiB | build s (dist) | peak MB | band max | band rms |"
        " band p99 | box max | box rms | surf max | rel max | IoU | depth mean / p99 | normals ° | its | capped |"
        " probes | frame ms |",
        "|" + "---|" * 23,
    ]
    for r in data["rows"]:
        e, x = r["error"], r["extent"]
        rnd = r.get("render") or {}
        t, th, img = rnd.get("trace", {}), rnd.get("trace_hash", {}), rnd.get("image", {})
        depth = f"{_g(img.get('depth_error_mean', 0) / x, 2)} / {_g(img.get('depth_error_p99', 0) / x, 2)}"
        lines.append(
            f"| {r['name']} | {r['kind']} | {r['max_level']} | {r['relative_error']:g}"
            + (f" (dup {r['duplicate_of']:g})" if "duplicate_of" in r else "")
            + f" | {r['leaves']} | {r['bytes_total'] / 1024:.0f} | {ta.gpu_bytes(r) / ta.MiB:.2f} |"
            f" {r['build_wall_seconds']:.2f} ({r['seconds']['distance_queries']:.2f}) | {r['peak_build_mb']:.0f} |"
            f" {_g(e['band']['max'] / x)} | {_g(e['band']['rms'] / x)} | {_g(e['band']['p99'] / x)} |"
            f" {_g(e['box']['max'] / x)} | {_g(e['box']['rms'] / x)} | {_g(e['surface']['max'] / x)} |"
            f" {_g(e.get('relative_max'))} | {_g(img.get('silhouette_iou'), 4)} |"
            f" {depth} |"
            f" {_g(img.get('normal_gradient_vertex_mean_deg'), 2)} / {_g(img.get('normal_smooth_vertex_mean_deg'), 2)}"
            f" | {_g(t.get('mean_iterations'))} / {_g(t.get('p99_iterations'))} / {_g(t.get('max_iterations'))} |"
            f" {t.get('capped_pixels', '–')} | {_g(t.get('probes_per_query'))} / {_g(th.get('probes_per_query'))} |"
            f" {_ms(t.get('frame_seconds'))} / {_ms(th.get('frame_seconds'))} |"
        )
    return lines + [""]


def _skipped(data: dict) -> list[str]:
    """Skipped configurations, grouped by mesh, kind and reason."""
    if not data["skipped"]:
        return []
    groups: dict[tuple, tuple[set, set]] = {}
    for s in data["skipped"]:
        levels, rels = groups.setdefault((s["name"], s["kind"], s["reason"]), (set(), set()))
        if s.get("level") is not None:
            levels.add(s["level"])
        if s.get("relative_error") is not None:
            rels.add(s["relative_error"])
    lines = ["## Skipped configurations", "", "| mesh | kind | levels | thresholds × size | why |",
             "|---|---|---|---|---|"]
    for (name, kind, reason), (levels, rels) in groups.items():
        lv = ", ".join(map(str, sorted(levels))) or "–"
        rel = ", ".join(f"{r:g}" for r in sorted(rels, reverse=True)) or "–"
        lines.append(f"| {name} | {kind} | {lv} | {rel} | {reason} |")
    return lines + [""]


def _notes() -> list[str]:
    return [
        "## Notes",
        "",
        "- Max errors come from a finite number of random points, so they are lower bounds of the true maxima;"
        " RMS and p99 are stable.",
        "- The band (two finest cells) narrows as the max level rises, so the same ADF measured with a deeper"
        " max level shows a smaller band error; the *surface* column (points on the mesh) is the level-independent"
        " one. Identical ADFs at deeper levels are therefore skipped rather than re-measured.",
        "- Timings on this 2-core machine vary with background load (other work ran during the sweep); every"
        " ratio compares numbers from the same run.",
        "- Open meshes (bunny, suzanne, teapot; spot is split at its UV seams but closed in space): our"
        " winding-number sign closes them; OpenVDB's Mesh to SDF Grid has no global inside/outside, so its meshed"
        " zero level loses much or most of their surface at some voxel sizes (area ratio in its table).",
        "",
    ]


#: The small measured table of ``python -m benchmarks.threshold`` (old and new split test side by side).
THRESHOLD_JSON = Path(__file__).resolve().parents[2] / "docs" / "benchmarks" / "threshold.json"


def _second_look(doc: dict) -> str:
    """The second look's clause of the threshold section, when the study ran with one."""
    dense = doc.get("dense_margin")
    if dense is None:
        return ""
    return (f"; cells {doc.get('dense_levels', 1)} level above the max level whose estimate lies between that and E"
            f" get a second look at their 8 octant centres and split only above {dense:g} E")


def threshold_promise(doc: dict | None) -> list[str]:
    """Section "The threshold as a promise" from ``benchmarks.threshold``'s JSON (None: a pointer to it)."""
    lines = ["## The threshold as a promise", ""]
    if doc is None:
        return lines + ["Not measured yet: run `python -m benchmarks.threshold`.", ""]
    la = doc.get("load_average") or [None]
    lines += [
        "Generated by `python -m benchmarks.threshold` (its own small table, old and new test side by side, built"
        " by the revision named here, which may be newer than the sweep's above;"
        f" git {doc.get('git')}, load average {_g(la[0])} on 2 shared"
        " cores). Each row builds the same mesh twice: with the old 19-point test (split when the estimate"
        " exceeds E) and with the new one"
        f" (split above {doc['margin']:g} E — the margin calibrated on the worst ratio of true to estimated"
        " leaf error, 2.45 — and, for boundary and surface ADFs, crossing cells above it split even when no child"
        " crosses" + _second_look(doc) + "). Max |ADF − exact| / E at"
        f" {doc['points']:,} fresh random points (a new seed per row; global: the whole cube, boundary/surface:"
        " the band within two finest cells of the surface). *promised*: only points in leaves where the build"
        " promises E, i.e. without the max-level leaves it reports in `threshold_unmet` (predicted from the"
        " ADF's own samples, no query); *unmet*: their share of the cube. E = 1/16 of the finest cell, plus the"
        " issue's case (sphere, level 7, E = 1e-3). Sphere: icosphere subdivision 5, r = 1; torus: R 1, r 0.35;"
        " bunny: the shared scan.",
        "",
        "| mesh | kind | level | E | old: max/E all | promised (share of points) | cells | s | new: max/E all |"
        " promised (share of points) | not promised (cube) | cells | s | cells × | s × |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["rows"]:
        o, n = r["old"], r["new"]
        lines.append(
            f"| {r['mesh']} | {r['kind']} | {r['level']} | {_g(r['E'])} | {_g(o['max_over_E_all'])} |"
            f" {_g(o['max_over_E_promised'])} ({_pct(o['promised_points'] / o['points'])}) | {o['cells']:,} |"
            f" {o['build_seconds']:.1f} | {_g(n['max_over_E_all'])} | **{_g(n['max_over_E_promised'])}**"
            f" ({_pct(n['promised_points'] / n['points'])}) | {_pct(n['unmet_volume_fraction'])} | {n['cells']:,} |"
            f" {n['build_seconds']:.1f} | {n['cells'] / o['cells']:.2f} |"
            f" {n['build_seconds'] / max(o['build_seconds'], 1e-9):.2f} |"
        )
    new = [r["new"]["max_over_E_promised"] for r in doc["rows"] if r["new"]["max_over_E_promised"] is not None]
    over = [f"{r['mesh']} {r['kind']} L{r['level']} ({_g(r['new']['max_over_E_promised'])})" for r in doc["rows"]
            if (r["new"]["max_over_E_promised"] or 0.0) > 1.0]
    old_over = sum((r["old"]["max_over_E_promised"] or 0.0) > 1.0 for r in doc["rows"])
    cells = sorted(r["new"]["cells"] / r["old"]["cells"] for r in doc["rows"])
    secs = sorted(r["new"]["build_seconds"] / max(r["old"]["build_seconds"], 1e-9) for r in doc["rows"])
    lines += [
        "",
        f"- Promised max/E with the new test: worst {_g(max(new) if new else None)} (bar ≤ 1.00); above 1:"
        f" {', '.join(over) if over else 'none'}. With the old test {old_over} of {len(doc['rows'])} rows were"
        " above 1 even where promised.",
        f"- Cost of the margin: cells × {_g(cells[len(cells) // 2])} (median; {_g(cells[0])}–{_g(cells[-1])}),"
        f" build seconds × {_g(secs[len(secs) // 2])} (median; {_g(secs[0])}–{_g(secs[-1])}; timings on a loaded"
        " 2-core machine, same run).",
        "- *max/E all* stays far above 1 where E = 1/16 of a cell is out of the max level's reach (the sphere's"
        " centre and the torus's core circle are kinks whose error halves per level; the scan has detail below a"
        " cell); the build says so (`threshold_unmet`) instead of promising it, and *not promised* is that share"
        " of the cube. The promised share of the points is what the promise covers: small at E = h/16 where the"
        " level cannot reach it; for boundary and surface ADFs only crossing leaves are promised, so band points"
        " in non-crossing leaves next to the surface are outside it too.",
        "",
    ]
    return lines


def _threshold_section() -> list[str]:
    doc = json.loads(THRESHOLD_JSON.read_text()) if THRESHOLD_JSON.is_file() else None
    return threshold_promise(doc)


def report(data: dict, plot_names: dict) -> str:
    """The markdown report; ``plot_names``: metric -> PNG file name (relative to the report)."""
    sections = (_header(data), _findings(data), _which_settings(data), _plots(plot_names), _seed_claims(data),
                _costs(data), _dense(data), _blender(data), _field_peers(data), _model(data), _threshold_section(),
                _all_rows(data), _skipped(data), _notes())
    lines = [line for section in sections for line in section]
    return "\n".join(lines)
