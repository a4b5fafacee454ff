"""Markdown report of the render benchmark (``docs/benchmarks/render.md``) from its JSON document."""

from __future__ import annotations

import statistics

from .measure import per_view_times, ratio_spread
from .pictures import PICTURES

KINDS = ("global", "boundary", "surface")


def _ms(seconds) -> str:
    return "n/a" if seconds is None else f"{1000 * seconds:.1f}"


def _mib(nbytes) -> str:
    return "n/a" if nbytes is None else f"{nbytes / 2**20:.1f}"


def _ratio(r: dict) -> str:
    if r["median"] is None:
        return "n/a"
    return f"{r['median']:.2f} ({r['min']:.2f}–{r['max']:.2f})"


def _pair(row: dict, a: str, b: str) -> dict:
    """Per-round frame-time ratio a/b of two fields of one row (the min–max shows the load's effect)."""
    f = row["fields"]
    if a not in f or b not in f:
        return {"median": None, "min": None, "max": None}
    return ratio_spread(per_view_times(f[a]), per_view_times(f[b]))


def _pair_best(row: dict, a: str, peers: tuple) -> dict:
    """Per-round frame-time ratio of field a to the fastest of ``peers`` in that round and view."""
    f = row["fields"]
    peers = [p for p in peers if p in f]
    if a not in f or not peers:
        return {"median": None, "min": None, "max": None}
    times = [per_view_times(f[p]) for p in peers]
    best = {view: [min(ts) for ts in zip(*(t[view] for t in times), strict=True)] for view in times[0]}
    return ratio_spread(per_view_times(f[a]), best)


DENSE_PEERS = ("dense", "dense/sphere")


def _header(data: dict) -> list[str]:
    plan = data["plan"]
    loads = [r.get("load_average_before") for r in data["rows"] if r.get("load_average_before")]
    load_txt = f"; 1-minute load average before each configuration {min(x[0] for x in loads):.1f}–" \
               f"{max(x[0] for x in loads):.1f}" if loads else ""
    gl = data.get("gl") or {}
    return [
        "# Render benchmark: tracing ADFs (hash, grid and brick layouts, leaf-aware tracer vs sphere march) and a"
        " dense 3D texture",
        "",
        f"Generated {data['generated']} by `python -m benchmarks.render{' --quick' if data['quick'] else ''}`"
        f" at git `{data['git']}` on {data['machine']['platform']} ({data['machine']['cpus']} CPUs) in"
        f" {data['sweep_seconds'] / 60:.1f} min; versions"
        f" {', '.join(f'{k} {v}' for k, v in data['versions'].items())}.",
        "",
        f"GL: {gl.get('renderer')} — {gl.get('version')}. **{data['real_gpu_note']}**: every frame time below is"
        " Mesa's llvmpipe rasterising on the CPU, so it ranks layouts and fields against each other; it is not a"
        " GPU frame time.",
        "",
        f"Setup: error threshold {data['relative_error']:.3g} × the mesh's largest extent; levels"
        f" {', '.join(map(str, plan['levels']))}; {plan['pixels']}² pixels; views {', '.join(plan['views'])} framing"
        " the mesh's bounding box (perspective, 35°); default tracer settings (ε = 0.05 finest cell, cap 64"
        " iterations, safety 0.9 for surface ADFs and 1 otherwise, gradient normals, over-relaxation ω = 1.1, rays"
        " from the pack's sublevel box; the sphere march steps plainly, as it did). Every (mesh, level) is one"
        " fresh process that builds the three kinds, packs each in the three layouts, traces the surface ADF also"
        " with the sphere march the project used before issue 15, computes the dense grid (traced by both tracers)"
        f" and times all of them round-robin: {plan['rounds']} rounds, each drawing every field once per view."
        " A frame time is the median over rounds of a `finish()`-bracketed draw, averaged over the views; ratios"
        " are medians of per-round ratios with their min–max in parentheses (the spread is the load's doing: the"
        f" 2 cores are shared with other work{load_txt}).",
        "",
        "Definitions: *iterations* are march steps per ray, *mean (hit)* over rays that hit (the seed's Fig. 4.3),"
        " *mean (traced)* over every ray that entered the box; *capped* rays reached the cap; *probes* are hash or"
        " grid texel fetches (`adf_hash`/`adf_grid`), per query (one per iteration plus the hit's normal) and per"
        " traced ray. Iterations and capped pixels are the same in `hash` and `grid` (same field, same floats; the"
        " table shows `hash`'s), `brick`'s 16-bit samples move them by a hair.",
    ]


def _main_table(rows: list[dict]) -> list[str]:
    lines = [
        "", "## Per mesh, kind and level", "",
        "| mesh | kind | L | leaves | iterations mean hit / traced | max | capped px | probes/query hash → grid |"
        " probes/ray hash → grid | frame ms hash / grid / brick | grid speed-up | brick / grid frame |"
        " GPU MiB hash / grid / brick |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        for kind in KINDS:
            h, g = row["fields"].get(f"{kind}/hash"), row["fields"].get(f"{kind}/grid")
            b = row["fields"].get(f"{kind}/brick") or {}
            if h is None or g is None:
                continue
            adf = row["adfs"][kind]
            # A smooth mesh meets the threshold before L: say so, the row is then the shallower ADF.
            level = f"{row['max_level']}" + ("" if adf["level_reached"] == row["max_level"]
                                             else f" (leaves ≤ {adf['level_reached']})")
            lines.append(
                f"| {row['name']} | {kind} | {level} | {adf['leaves']} |"
                f" {h['mean_iterations']:.2f} / {h['mean_iterations_traced']:.2f} | {h['max_iterations']} |"
                f" {h['capped_pixels']} | {h['probes_per_query']:.2f} → {g['probes_per_query']:.2f} |"
                f" {h['probes_per_ray']:.1f} → {g['probes_per_ray']:.1f} |"
                f" {_ms(h['frame_seconds'])} / {_ms(g['frame_seconds'])} / {_ms(b.get('frame_seconds'))} |"
                f" {_ratio(_pair(row, f'{kind}/hash', f'{kind}/grid'))} |"
                f" {_ratio(_pair(row, f'{kind}/brick', f'{kind}/grid'))} |"
                f" {_mib(h['bytes'])} / {_mib(g['bytes'])} / {_mib(b.get('bytes'))} |"
            )
    return lines


SPHERE = "surface/grid/sphere"


def _f(x, fmt="{:.2f}") -> str:
    return "n/a" if x is None else fmt.format(x)


def _tracer_table(rows: list[dict]) -> list[str]:
    """The leaf-aware tracer against the sphere march it replaced (surface ADFs, grid layout)."""
    rows = [r for r in rows if SPHERE in r["fields"] and "surface/grid" in r["fields"]]
    if not rows:
        return []
    lines = [
        "", "## The leaf-aware tracer against the sphere march it replaced (issue 15)", "",
        "Surface ADFs, `grid` layout, the views above, cap 64. *sphere*: the plain sphere march the project traced"
        " with before (`benchmarks/render/sphere_march.frag.glsl`, one sample per iteration); *leaf*: the project's"
        " tracer (`shaders/trace.frag.glsl`: a leaf whose corners all exceed c + ε is skipped to its exit and past it"
        " by the spheres of the exit and of its corners, the first root of the trilinear cubic is solved inside"
        " the others). *Silhouette band*: traced pixels within 2 px of the edge of the hit mask (the grazing rays,"
        " hits and misses); *interior*: hits outside it. Images: IoU of the hit masks against the sphere march at"
        " cap 64 and at cap 1024 (where it no longer caps), distance between the two hit points where both hit and"
        " |d − c| of the field at the leaf tracer's hits, in units of ε (= 0.05 finest cell).",
        "",
        "| mesh | L | iterations hit sphere → leaf | traced | capped px | silhouette band | interior |"
        " frame ms sphere / leaf | speed-up | IoU vs sphere cap 64 / 1024 | depth vs cap 1024 mean / p99 / max (ε) |"
        r" \|d − c\| at hits max (ε) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        sp, lf = row["fields"][SPHERE], row["fields"]["surface/grid"]
        cmp = row.get("tracer_vs_sphere") or {}
        c64 = [v["cap64"] for v in cmp.values()]
        c1k = [v["cap1024"] for v in cmp.values()]

        def worst(items, key, fn=max):
            vals = [x[key] for x in items if x.get(key) is not None]
            return fn(vals) if vals else None

        lines.append(
            f"| {row['name']} | {row['max_level']} | {sp['mean_iterations']:.2f} → {lf['mean_iterations']:.2f} |"
            f" {sp['mean_iterations_traced']:.2f} → {lf['mean_iterations_traced']:.2f} |"
            f" {sp['capped_pixels']} → {lf['capped_pixels']} |"
            f" {_f(sp.get('mean_iterations_silhouette'))} → {_f(lf.get('mean_iterations_silhouette'))} |"
            f" {_f(sp.get('mean_iterations_interior'))} → {_f(lf.get('mean_iterations_interior'))} |"
            f" {_ms(sp['frame_seconds'])} / {_ms(lf['frame_seconds'])} | {_ratio(_pair(row, SPHERE, 'surface/grid'))} |"
            f" {_f(worst(c64, 'iou', min), '{:.4f}')} / {_f(worst(c1k, 'iou', min), '{:.4f}')} |"
            f" {_f(worst(c1k, 'depth_mean_eps'))} / {_f(worst(c1k, 'depth_p99_eps'))} /"
            f" {_f(worst(c1k, 'depth_max_eps'), '{:.1f}')} | {_f(worst(c1k, 'field_max_eps'))} |"
        )
    lines += ["", "IoU, depth and |d − c|: the worst view of each row."]
    return lines


def _oblique(rows: list[dict]) -> list[str]:
    rows = [r for r in rows if r.get("oblique")]
    if not rows:
        return []
    lines = [
        "", "## Issue 15's oblique camera", "",
        "Surface ADF, `grid` layout, 35° vertical FOV looking at the mesh's bounding-box centre along (0.3, −1, 0.4)"
        " from 1.05× the distance that fits its bounding sphere, z up; silhouette IoU against the rasterised mesh.",
        "",
        "| mesh | L | pixels | tracer | cap | mean iterations hit / traced | capped px | silhouette band iterations |"
        " interior | silhouette IoU vs mesh |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        o = row["oblique"]
        for label, name in (("sphere", "sphere march"), ("sphere_cap1024", "sphere march"),
                            ("leaf_cube", "leaf, plain steps, rays from the cube"),
                            ("leaf_plain", "leaf, plain steps"), ("leaf", "leaf (default: ω 1.1)")):
            e = o.get(label)
            if e is None:  # a report of a run before the variants
                continue
            lines.append(
                f"| {row['name']} | {row['max_level']} | {o['pixels']}² | {name} | {e['max_iter']} |"
                f" {e['mean_iterations']:.2f} / {e['mean_iterations_traced']:.2f} | {e['capped_pixels']} |"
                f" {_f(e.get('mean_iterations_silhouette'))} | {_f(e.get('mean_iterations_interior'))} |"
                f" {e['silhouette_iou_mesh']:.5f} |")
        c = o["leaf_vs_sphere_cap1024"]
        lines += ["", f"{row['name']}: leaf tracer vs the sphere march at cap 1024: IoU {c['iou']:.5f}"
                  f" ({c['only_img']} / {c['only_ref']} pixels hit by one only), hit points"
                  f" {_f(c.get('depth_mean_eps'))} / {_f(c.get('depth_p99_eps'))} /"
                  f" {_f(c.get('depth_max_eps'), '{:.1f}')}"
                  f" ε apart (mean / p99 / max), |d − c| at the leaf tracer's hits at most"
                  f" {_f(c.get('field_max_eps'))} ε."]
        c = o.get("leaf_vs_leaf_cube")
        if c:
            lines += ["", f"{row['name']}: the default leaf tracer vs plain steps from the cube (the tracer before the"
                      f" sublevel box and the default over-relaxation): IoU {c['iou']:.5f} ({c['only_img']} /"
                      f" {c['only_ref']} pixels hit by one only), hit points {_f(c.get('depth_mean_eps'))} /"
                      f" {_f(c.get('depth_p99_eps'))} / {_f(c.get('depth_max_eps'), '{:.1f}')} ε apart"
                      f" (mean / p99 / max), {c.get('depth_over_2eps', 0)} more than 2 ε."]
    return lines


def _mem(row: dict, label: str) -> str:
    """Dense texture bytes / the ADF field's GPU bytes."""
    f, d = row["fields"].get(label), row["fields"]["dense"]
    return f"{d['bytes'] / f['bytes']:.1f}" if f else "n/a"


def _source(dense: dict) -> str:
    """Where the dense grid's values came from: exact queries, or the global ADF when those would take too long."""
    return "exact" if dense.get("source", "exact") == "exact" else "global ADF¹"


def _dense_table(rows: list[dict]) -> list[str]:
    lines = [
        "", "## Dense 3D texture at the same finest resolution", "",
        "The peer of `benchmarks/tradeoff/dense.py`: exact signed distance at all (2^L + 1)³ lattice points in one"
        " R32F 3D texture, traced by the same `trace.frag.glsl` through a drop-in `adf_query.glsl` (one"
        " `texelFetch` per corner, no hash). *Frame ratio* = ADF frame time / dense frame time (> 1: the ADF is"
        " slower), per round; *memory ratio* = dense texture bytes / ADF GPU bytes. *dense iterations* come from"
        " the exact field, so they compare with the global ADF's. *dense ms, sphere march*: the same grid traced by"
        " the sphere march the project used before issue 15 (on a grid whose every leaf is a finest cell the"
        " leaf-aware march has no large leaf to skip); *vs the faster dense tracer*: per round, the surface ADF's"
        " frame time over the faster of the two dense frames. Every ADF program is compiled for its pack's query"
        " paths only (`adf_addon/shading/query_paths.py`).",
        "",
        "| mesh | L | values | dense MiB | dense iterations hit / traced | dense ms | dense ms, sphere march |"
        " frame ratio surface hash | surface grid | surface brick | vs the faster dense tracer | boundary grid |"
        " memory ratio surface hash / grid | boundary grid | global grid |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    skipped = []
    for row in rows:
        d = row["fields"].get("dense")
        if d is None:
            skipped.append(f"{row['name']} L{row['max_level']}: {row['dense'].get('skipped')}")
            continue

        lines.append(
            f"| {row['name']} | {row['max_level']} | {_source(row['dense'])} | {_mib(d['bytes'])} |"
            f" {d['mean_iterations']:.2f} / {d['mean_iterations_traced']:.2f} | {_ms(d['frame_seconds'])} |"
            f" {_ms((row['fields'].get('dense/sphere') or {}).get('frame_seconds'))} |"
            f" {_ratio(_pair(row, 'surface/hash', 'dense'))} | {_ratio(_pair(row, 'surface/grid', 'dense'))} |"
            f" {_ratio(_pair(row, 'surface/brick', 'dense'))} |"
            f" {_ratio(_pair_best(row, 'surface/grid', DENSE_PEERS))} |"
            f" {_ratio(_pair(row, 'boundary/grid', 'dense'))} |"
            f" {_mem(row, 'surface/hash')} / {_mem(row, 'surface/grid')} |"
            f" {_mem(row, 'boundary/grid')} | {_mem(row, 'global/grid')} |"
        )
    resampled = [f"{r['name']} L{r['max_level']}: {r['dense']['source']}" for r in rows
                 if "dense" in r["fields"] and r["dense"].get("source", "exact") != "exact"]
    if resampled:
        lines += ["", "¹ The global ADF reconstructed at the lattice points (error below its threshold everywhere),"
                  " because the exact queries would take too long on this machine; the texture, its bytes and its"
                  " lookup are the same. " + "; ".join(resampled) + "."]
    if skipped:
        lines += ["", "Dense grid not computed: " + "; ".join(skipped) + "."]
    return lines


def _surface_table(rows: list[dict]) -> tuple[list[str], list[float]]:
    lines = [
        "", "## Surface vs boundary ADF frame time (the seed: surface about 15% slower)", "",
        "| mesh | L | leaves boundary → surface | iterations traced boundary → surface |"
        " frame ratio surface/boundary hash | grid |",
        "|---|---|---|---|---|---|",
    ]
    medians = []
    for row in rows:
        f = row["fields"]
        if "surface/hash" not in f or "boundary/hash" not in f:
            continue
        rh, rg = _pair(row, "surface/hash", "boundary/hash"), _pair(row, "surface/grid", "boundary/grid")
        medians += [r["median"] for r in (rh, rg) if r["median"] is not None]
        lines.append(
            f"| {row['name']} | {row['max_level']} | {row['adfs']['boundary']['leaves']} →"
            f" {row['adfs']['surface']['leaves']} | {f['boundary/hash']['mean_iterations_traced']:.2f} →"
            f" {f['surface/hash']['mean_iterations_traced']:.2f} | {_ratio(rh)} | {_ratio(rg)} |"
        )
    return lines, medians


def _pictures(data: dict) -> list[str]:
    rows = [r for r in data["rows"] if r.get("pictures")]
    if not rows:
        return []
    folder = data.get("picture_dir", ".")
    prefix = "" if folder in ("", ".") else folder.rstrip("/") + "/"
    names = list(PICTURES)
    lines = ["", "## Pictures (iso view, every view mode)", "",
             "Surface ADFs, `grid` layout; the shaded-smooth picture uses the `rgb8` normal texture (seed 4.4.2),"
             " the iteration heat map runs from light green (1) to dark blue (the cap), capped rays red (Fig. 4.3).",
             "", "| mesh | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for row in rows:
        cells = [f"![{row['name']} {n}]({prefix}render-{row['name']}-{n}.png)" for n in names]
        lines.append(f"| {row['name']} L{row['max_level']} | " + " | ".join(cells) + " |")
    return lines


def _summary(rows: list[dict], surface_medians: list[float]) -> list[str]:
    grid_speedups = [_pair(r, f"{k}/hash", f"{k}/grid")["median"] for r in rows for k in KINDS
                     if f"{k}/hash" in r["fields"]]
    grid_speedups = [x for x in grid_speedups if x]
    probes = [(r["fields"][f"{k}/hash"]["probes_per_query"], r["fields"][f"{k}/grid"]["probes_per_query"])
              for r in rows for k in KINDS if f"{k}/hash" in r["fields"]]
    dense_ratio = [_pair(r, "surface/grid", "dense")["median"] for r in rows if "dense" in r["fields"]]
    dense_ratio = [x for x in dense_ratio if x]
    dense_best = [_pair_best(r, "surface/grid", DENSE_PEERS)["median"] for r in rows if "dense/sphere" in r["fields"]]
    dense_best = [x for x in dense_best if x]
    dense_mem = [r["fields"]["dense"]["bytes"] / r["fields"]["surface/grid"]["bytes"] for r in rows
                 if "dense" in r["fields"] and "surface/grid" in r["fields"]]
    lines = ["", "## Summary", ""]
    tracer = [(r["max_level"], r["name"], r["fields"][SPHERE]["mean_iterations"],
               r["fields"]["surface/grid"]["mean_iterations"], r["fields"]["surface/grid"]["capped_pixels"])
              for r in rows if SPHERE in r["fields"]]
    if tracer:
        top = max(t[0] for t in tracer)
        at = [t for t in tracer if t[0] == top]
        lines.append(
            f"- Leaf-aware tracer, surface ADFs at level {top}: mean iterations per hit pixel"
            f" {min(t[3] for t in at):.2f}–{max(t[3] for t in at):.2f} (the sphere march it replaced:"
            f" {min(t[2] for t in at):.2f}–{max(t[2] for t in at):.2f}), capped pixels"
            f" {sum(t[4] for t in at)} over all views.")
        speed = [_pair(r, SPHERE, "surface/grid")["median"] for r in rows if SPHERE in r["fields"]]
        speed = [x for x in speed if x]
        if speed:
            lines.append(f"- Leaf-aware tracer frame-time speed-up over the sphere march (surface, `grid`): median"
                         f" {statistics.median(speed):.2f}× (configurations {min(speed):.2f}–{max(speed):.2f}×).")
    if probes:
        lines.append(f"- Probes per query: `hash` (seed) {statistics.mean(p[0] for p in probes):.2f} on average"
                     f" (range {min(p[0] for p in probes):.2f}–{max(p[0] for p in probes):.2f}), `grid`"
                     f" {statistics.mean(p[1] for p in probes):.2f} ({min(p[1] for p in probes):.2f}–"
                     f"{max(p[1] for p in probes):.2f}).")
    if grid_speedups:
        lines.append(f"- `grid` frame-time speed-up over `hash`: median {statistics.median(grid_speedups):.2f}×"
                     f" (configurations {min(grid_speedups):.2f}–{max(grid_speedups):.2f}×).")
    brick = [_pair(r, f"{k}/brick", f"{k}/grid")["median"] for r in rows for k in KINDS if f"{k}/brick" in r["fields"]]
    brick = [x for x in brick if x]
    brick_mem = [r["fields"][f"{k}/brick"]["bytes"] / r["fields"][f"{k}/grid"]["bytes"] for r in rows for k in KINDS
                 if f"{k}/brick" in r["fields"]]
    if brick:
        lines.append(f"- `brick` (shared 16-bit samples, the add-on's stored default) / `grid` frame time: median"
                     f" {statistics.median(brick):.2f} (configurations {min(brick):.2f}–{max(brick):.2f}); its GPU"
                     f" bytes {min(brick_mem):.2f}–{max(brick_mem):.2f}× `grid`'s.")
    if dense_ratio:
        lines.append(f"- Surface ADF (`grid`) frame time / dense 3D texture (both traced by the project's tracer):"
                     f" median {statistics.median(dense_ratio):.2f} ({min(dense_ratio):.2f}–{max(dense_ratio):.2f};"
                     f" {_by_level(rows, 'surface/grid', 'dense')}); dense texture bytes / surface ADF (`grid`) bytes:"
                     f" {min(dense_mem):.1f}–{max(dense_mem):.1f}.")
    brick_dense = [_pair(r, "surface/brick", "dense")["median"] for r in rows if "dense" in r["fields"]]
    brick_dense = [x for x in brick_dense if x]
    if brick_dense:
        lines.append(f"- Surface ADF (`brick`, the add-on's stored default) frame time / dense 3D texture: median"
                     f" {statistics.median(brick_dense):.2f} ({min(brick_dense):.2f}–{max(brick_dense):.2f};"
                     f" {_by_level(rows, 'surface/brick', 'dense')}).")
    if dense_best:
        lines.append(f"- Surface ADF (`grid`) frame time / the faster dense tracer per round (the dense grid traced"
                     f" by the project's tracer or by the sphere march): median {statistics.median(dense_best):.2f}"
                     f" ({min(dense_best):.2f}–{max(dense_best):.2f}).")
    if surface_medians:
        lines.append(f"- Surface / boundary frame time: median {statistics.median(surface_medians):.2f}"
                     f" ({min(surface_medians):.2f}–{max(surface_medians):.2f}) over meshes, levels and layouts"
                     " (the seed: about 1.15).")
    return lines


def _by_level(rows: list[dict], a: str, b: str) -> str:
    """'L6 x, L7 y, L8 z': the median over meshes of the per-configuration median ratio a/b, per level."""
    by_level = {}
    for r in rows:
        m = _pair(r, a, b)["median"]
        if m:
            by_level.setdefault(r["max_level"], []).append(m)
    return ", ".join(f"L{lv} {statistics.median(v):.2f}" for lv, v in sorted(by_level.items()))


def _notes(rows: list[dict]) -> list[str]:
    """Readings of the tables, with the numbers they rest on computed here (so a rerun keeps them true)."""
    lines = ["", "## Notes", ""]
    iters = [r["fields"]["surface/hash"]["mean_iterations_traced"]
             / r["fields"]["boundary/hash"]["mean_iterations_traced"]
             for r in rows if "surface/hash" in r["fields"] and "boundary/hash" in r["fields"]]
    frames = [_pair(r, "surface/hash", "boundary/hash")["median"] for r in rows if "surface/hash" in r["fields"]]
    frames = [x for x in frames if x]
    if iters and frames:
        lines.append(
            f"- Surface vs boundary: the surface ADF's rays take {statistics.mean(iters):.2f}× the iterations"
            " (safety factor 0.9 against 1, seed 4.3) and its frames"
            f" {statistics.mean(frames):.2f}× the time (`hash`, mean over meshes and levels): the extra leaves"
            " barely change what a query costs (probes per query are alike), the extra iterations are the price,"
            " and part of each frame (the proxy, the box test, the normal and shading) does not grow with them.")
    if any("dense" in r["fields"] for r in rows):
        probes = {}
        for r in rows:
            if "surface/grid" in r["fields"]:
                probes.setdefault(r["max_level"], []).append(r["fields"]["surface/grid"]["probes_per_query"])
        hashed = ", ".join(f"L{lv} {statistics.mean(v):.2f}" for lv, v in sorted(probes.items()))
        lines.append(
            f"- Dense 3D texture: ADF (`grid`) / dense frame ratio by level {_by_level(rows, 'surface/grid', 'dense')}"
            f" (`brick`: {_by_level(rows, 'surface/brick', 'dense')}). A dense query is 8 independent `texelFetch`es"
            " of one texture; a `grid` query one index-grid fetch, then for leaves deeper than the grid's level 6"
            f" hash probes (grid and hash fetches per query, surface ADFs: {hashed}), then two dependent fetches of"
            " the leaf's corners; a `brick` query one index fetch, then either a coarse leaf's 2 corner texels and"
            " its range or a brick header and 8 atlas texels. llvmpipe executes both sides of every branch (a"
            " uniform one too, and a divergent one on a GPU), so until issue 15's last step the `grid` programs also"
            " ran the brick code and the hit's normal ran two queries (the run at git `bac1d3f`: median 1.92, L6 2.11,"
            " L7 1.92, L8 1.40); each program is now compiled for its pack's paths (`shading/query_paths.py`), the"
            " images bit-identical. What is left: the hash at levels 7 and 8 (every lane pays it when one needs"
            " it), the brick's two leaf kinds both fetched, and at level 6 a dense texture of 1 MiB that stays in"
            f" the CPU caches while at level 8 (65 MiB) it does not and the ADF, {_smaller(rows)} smaller, gains."
            " A GPU's texture cache and memory bandwidth would change these ratios; they were not measured here.")
    capped = [(r["fields"]["surface/grid"]["capped_pixels"], r["fields"]["surface/grid"]["traced_pixels"])
              for r in rows if "surface/grid" in r["fields"]]
    if capped:
        worst = max(c / t for c, t in capped if t)
        lines.append(
            f"- Capped rays (at most {100 * worst:.2f}% of the traced rays) are grazing rays along silhouettes,"
            " which sphere tracing approaches in ever smaller steps (seed Fig. 4.2); the cap of 64 follows the"
            " seed's Fig. 4.3. The same rays are capped in both layouts.")
    lines.append(
        "- Frame times were measured while other work loaded the 2 cores (load averages above); the per-round"
        " ratios' min–max show how far a single round can stray, which is why only medians of round-robin ratios"
        " are compared.")
    return lines


def _smaller(rows: list[dict]) -> str:
    """'a–b×': dense bytes / surface ADF (`grid`) bytes at the deepest level measured."""
    top = max(r["max_level"] for r in rows)
    ratios = [r["fields"]["dense"]["bytes"] / r["fields"]["surface/grid"]["bytes"] for r in rows
              if r["max_level"] == top and "dense" in r["fields"] and "surface/grid" in r["fields"]]
    return f"{min(ratios):.0f}–{max(ratios):.0f}×" if ratios else "much"


def report(data: dict) -> str:
    rows = data["rows"]
    surface_lines, surface_medians = _surface_table(rows)
    lines = _header(data) + _summary(rows, surface_medians) + _main_table(rows) + _tracer_table(rows)
    lines += _oblique(rows) + _dense_table(rows)
    lines += surface_lines + _notes(rows) + _pictures(data)
    return "\n".join(lines) + "\n"
