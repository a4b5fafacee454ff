"""``docs/benchmarks/scene.md`` from the benchmark's JSON."""

from __future__ import annotations

MiB = 2**20


def _mib(n) -> str:
    return f"{n / MiB:.3g}"


def figures(d: dict) -> list:
    """``(figure, bar, measured, met)`` of the issue's figures."""
    rows = d["view"]["rows"]
    levels = [r["level_reached"] for r in rows]
    max_levels = [r["max_level"] for r in rows]
    mono = all(a >= b for a, b in zip(max_levels, max_levels[1:], strict=False)) and all(
        a >= b for a, b in zip(levels, levels[1:], strict=False))
    frac = d["view"]["gpu_fraction_of_nearest"]
    frac_hash = d["view"]["gpu_fraction_of_nearest_hash"]
    frac_fit = d["view"]["gpu_fraction_of_nearest_grid_fitted"]
    frac_brick = d["view"].get("gpu_fraction_of_nearest_brick")
    layout = d.get("stored_layout", "grid")
    worst = max(r["measured_pixel_error"] for r in rows)
    iou = d["images"]["view_vs_nearest"]["iou"]
    b = d["budget"]
    return [
        ("levels never increase with distance", "non-increasing",
         f"max levels {max_levels}, reached {levels}", mono),
        ("behind the camera / outside the frustum get no ADF", "both skipped",
         "; ".join(f"{k}: {v}" for k, v in d["skipped"].items()), set(d["skipped"]) == {"behind", "outside"}),
        ("total GPU bytes vs all five at the nearest one's level", "<= 40%",
         f"stored `{layout}` packs: {frac:.1%} ({_mib(d['view']['gpu_bytes'])} of "
         f"{_mib(d['nearest']['gpu_bytes'])} MiB); `hash` packs {frac_hash:.1%}; "
         + (f"`brick` packs {frac_brick:.1%}; " if frac_brick is not None else "")
         + f"`grid` with its index level fitted per ADF {frac_fit:.1%}", frac <= 0.40),
        ("each object's measured near-surface error, projected from its nearest point", "<= 1.5 px",
         f"worst {worst:.2f} px", worst <= 1.5),
        ("camera image against the all-at-one-level scene: silhouette IoU", ">= 0.99", f"{iou:.4f}", iou >= 0.99),
        ("budget of half the unconstrained plan: the plan fits and says what it relaxed", "fits",
         f"predicted {_mib(b['predicted_gpu_bytes'])} of {_mib(b['budget_bytes'])} MiB, relaxed: "
         + ", ".join(f"{k} to {v:.2f} px" for k, v in b["relaxed"].items()), bool(b["fits"] and b["relaxed"])),
    ]


def write_report(d: dict) -> str:
    v, n, b = d["view"], d["nearest"], d["budget"]
    near = v["rows"][0]
    w, h = d["size"]
    lines = [
        "# Scene benchmark: ADFs for what the camera sees" + (" (quick)" if d["quick"] else ""),
        "",
        "`python -m benchmarks.scene` (`benchmarks/scene/`), report by `benchmarks/scene/report.py`; "
        "`--report-only` rewrites it from `scene.json`.",
        "",
        f"Five Suzannes (`../shared/meshes/suzanne.obj`, each its own object and ADF, scale {d['scale']:g}) at "
        f"{', '.join(f'{x:g}' for x in d['distances'])} units along the camera axis, spread across the image so "
        "that none hides another, one behind the camera and one outside the frustum; camera FOV "
        f"{d['fov_deg']:g} degrees across {w} x {h}. Boundary ADFs, built with explicit settings and packed by "
        f"`adf_addon.gpu.pack` in the layout Build ADF stores by default (`{d.get('stored_layout', 'grid')}`; "
        "also in `hash` and in `grid` with its index level fitted to each ADF, for comparison).",
        "",
        f"* **view**: `planning.view.plan_view` at {d['pixel_error']:g} px (max level {d['max_level']}): each "
        "object's pixel error becomes a target error in its local units, which the trade-off model turns into "
        "a level and threshold (`planning.target.plan`).",
        f"* **nearest**: every visible object with the nearest one's settings (level {n['max_level']}, threshold "
        f"{n['threshold']:.3g}): one level for the whole scene.",
        "* **budget**: the view plan with a scene GPU budget of half the view plan's predicted bytes.",
        "",
        "Suzanne is scaled down because at scale 1 the nearest copy overfills the frame at 3 units (her "
        "2.7-unit width spans about 1,200 px) and no level gets her to 1.5 px: the trade-off sweep measured her "
        "band max error at 0.0012-0.0014 of her size from level 9 on, whatever the threshold (`tradeoff.md`: "
        "her open eye rims keep it from halving per level), which is 1.6-1.8 px at scale 1 and 3 units; the "
        "model's floor for open meshes (2 finest cells) would ask for level 12. At this scale the nearest needs "
        f"level {near['max_level']}.",
        "",
        "## The issue's figures",
        "",
        "| figure | bar | measured | met |",
        "|---|---|---|---|",
    ]
    for fig, bar, measured, met in figures(d):
        lines.append(f"| {fig} | {bar} | {measured} | {'yes' if met else '**no**'} |")
    lines += [
        "",
        "## Per object",
        "",
        "Pixel errors: the measured band max error (within two finest cells of the surface, "
        f"{50_000:,} fresh points) times the object's pixels per local unit from its most demanding visible "
        "point (the planner's measure). GPU: the packs' own byte counts: *stored* in the default layout "
        f"(`{d.get('stored_layout', 'grid')}`, what the trade-off model's `predicted_gpu_bytes` predicts), "
        "*hash*, *brick* (16-bit sample bricks, `adf_addon.gpu.pack`'s own default), and *fitted*: the grid "
        "layout with the index level (`pack(grid_level=...)`) that makes the smallest pack of that ADF.",
        "",
        "| object | max level | reached | threshold | px / local unit | predicted px | measured px | "
        "predicted GPU MiB | GPU MiB stored / hash / brick / fitted | build s |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in v["rows"]:
        lines.append(
            f"| {r['name']} | {r['max_level']} | {r['level_reached']} | {r['threshold']:.3g} | "
            f"{r['px_per_local']:.1f} | {r['predicted_pixel_error']:.2f} | {r['measured_pixel_error']:.2f} | "
            f"{_mib(r['predicted_gpu_bytes'])} | {_mib(r['gpu_bytes'])} / {_mib(r['gpu_bytes_hash'])} / "
            f"{_mib(r.get('gpu_bytes_brick', 0))} / "
            f"{_mib(r['gpu_bytes_grid_fitted'])} | "
            f"{r['build_seconds']:.2f} |")
    for name, reason in d["skipped"].items():
        lines.append(f"| {name} | skipped: {reason} | | | | | | | | |")
    ax = d.get("on_axis")
    if ax:
        lines += [
            "",
            "### Exactly on the camera axis",
            "",
            "The issue's literal layout (each Suzanne straight ahead; the nearest hides the others, and the "
            "planner does not consider occlusion): settings "
            + ("identical to the spread layout's" if ax["same_settings_as_spread"] else "as below") + "; GPU "
            f"{_mib(ax['gpu_bytes'])} MiB = {ax['gpu_bytes'] / ax['nearest_gpu_bytes']:.1%} of all five at the "
            "nearest one's level; skipped: " + ", ".join(f"{k} ({v})" for k, v in ax["skipped"].items()) + ".",
            "",
            "| object | max level | reached | predicted px | measured px |",
            "|---|---|---|---|---|",
        ]
        for r in ax["rows"]:
            lines.append(f"| {r['name']} | {r['max_level']} | {r['level_reached']} | "
                         f"{r['predicted_pixel_error']:.2f} | {r['measured_pixel_error']:.2f} |")
    lines += [
        "",
        "## View plan against one level for the scene",
        "",
        "| | view | nearest | ratio |",
        "|---|---|---|---|",
        f"| GPU MiB (stored, `{d.get('stored_layout', 'grid')}`) | {_mib(v['gpu_bytes'])} | {_mib(n['gpu_bytes'])} | "
        f"{v['gpu_bytes'] / n['gpu_bytes']:.3f} |",
        f"| GPU MiB (`hash`) | {_mib(v['gpu_bytes_hash'])} | {_mib(n['gpu_bytes_hash'])} | "
        f"{v['gpu_bytes_hash'] / n['gpu_bytes_hash']:.3f} |",
        f"| GPU MiB (`brick`) | {_mib(v.get('gpu_bytes_brick', 0))} | {_mib(n.get('gpu_bytes_brick', 0))} | "
        f"{v.get('gpu_bytes_brick', 0) / max(n.get('gpu_bytes_brick', 0), 1):.3f} |",
        f"| GPU MiB (`grid`, index level fitted) | {_mib(v['gpu_bytes_grid_fitted'])} | "
        f"{_mib(n['gpu_bytes_grid_fitted'])} | {v['gpu_bytes_grid_fitted'] / n['gpu_bytes_grid_fitted']:.3f} |",
        f"| predicted GPU MiB (model, grid) | {_mib(v['predicted_gpu_bytes'])} | {_mib(n['predicted_gpu_bytes'])} | "
        f"{v['predicted_gpu_bytes'] / n['predicted_gpu_bytes']:.3f} |",
        f"| build seconds (sum of the five) | {v['build_seconds']:.2f} | {n['build_seconds']:.2f} | "
        f"{v['build_seconds_ratio']:.3f} |",
        f"| plan seconds (probes included) | {v['plan_seconds']:.2f} | – | |",
        f"| worst measured pixel error | {max(r['measured_pixel_error'] for r in v['rows']):.2f} | "
        f"{max(n['measured_pixel_error']):.2f} | |",
        "",
        "Build seconds are single runs taken in the same process one after the other (ratios are what to "
        "read; the machine is shared, load below): the five identical builds of the one-level scene took "
        f"{min(n['build_seconds_each']):.2f} / {d['median_build_seconds_nearest']:.2f} / "
        f"{max(n['build_seconds_each']):.2f} s (min / median / max), which shows the noise. The planning "
        "probes (two level-5/6 builds of the mesh, once per distinct mesh) are counted under plan seconds, "
        "not build seconds.",
        "",
        "## Camera images",
        "",
        "Traced by `adf_addon.gl` (each ADF at its world matrix, the view folded into the camera; composited "
        "by depth); *mesh* is the exact triangles rasterised with the same camera. Depth error: the distance "
        "between a pixel's two surface points, in pixels on screen at that point (pixels where both images hit "
        "the same object).",
        "",
        "| images | silhouette IoU | depth error px: mean | p99 | max | pixels |",
        "|---|---|---|---|---|---|",
    ]
    for name, c in d["images"].items():
        e = c["depth_error_px"]
        lines.append(f"| {name.replace('_', ' ')} | {c['iou']:.4f} | {e['mean']:.3f} | {e['p99']:.3f} | "
                     f"{e['max']:.3f} | {e['pixels']:,} |")
    p = d["pictures"]
    lines += [
        "",
        f"View plan: ![view]({p['view']})",
        "",
        f"All at the nearest one's level: ![nearest]({p['nearest']})",
        "",
        f"Where they differ (red: only the view plan hits, blue: only the one-level scene): "
        f"![difference]({p['difference']})",
        "",
        f"Half budget: ![budget]({p['budget']})",
        "",
        f"Exact meshes: ![mesh]({p['mesh']})",
        "",
        "## Half the budget",
        "",
        f"Budget {_mib(b['budget_bytes'])} MiB (half the view plan's predicted {_mib(v['predicted_gpu_bytes'])}); "
        f"the plan {'fits' if b['fits'] else 'does not fit'} at {_mib(b['predicted_gpu_bytes'])} MiB predicted, "
        f"{_mib(b['gpu_bytes'])} MiB measured (stored layout). The relaxation coarsens one level at a time, in "
        "rounds over the ADFs, least screen area first, until the prediction fits, then gives back the levels "
        "the fit did not need, largest on screen first.",
        "",
        "| object | screen px | max level | relaxed | predicted px | measured px | GPU MiB |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in b["rows"]:
        lines.append(f"| {r['name']} | {r['screen_area']:.0f} | {r['max_level']} | {'yes' if r['relaxed'] else 'no'} | "
                     f"{r['predicted_pixel_error']:.2f} | {r['measured_pixel_error']:.2f} | {_mib(r['gpu_bytes'])} |")
    lines += [
        "",
        "## Notes",
        "",
        "* **The 40% figure and the layouts.** Build ADF stores the *Automatic* layout by default (bricks, or"
        " `grid` where that is smaller: deep sparse ADFs). The `grid` layout alone would miss the figure: its"
        " (2^min(L,6))^3 index texture (8 bytes a texel: 2 MiB from level 6 up) is the same for a Suzanne 6"
        " pixels wide as for one filling the frame, so the far objects would cost about as much as the near"
        " ones (49% in this benchmark's run before the brick layout; see the *hash* and *fitted* columns,"
        " which grow with the cells). These figures are each pack's own `bytes['total']`, so they follow the"
        " layouts when they change.",
        "* The `brick` layout (16-bit sample bricks) is the smallest for the shallow far copies but grows"
        " with the level of these threshold-limited ADFs (compare the *brick* column per object); measured"
        " here, not analysed.",
        "* The budget is only as good as the model's prediction: on Suzanne it over-predicts the deep levels "
        "(compare *predicted GPU* with *stored* per object above), so relaxing the nearest copy by a level "
        "saved far less in the stored packs than predicted, and the relaxed objects' measured pixel errors "
        "stayed well below their predicted ones (the measured band error of this open mesh stalls near its "
        "eye holes, so a level less costs little accuracy there).",
        "* Occlusion is not considered: an object in the frustum but hidden behind another is planned "
        "as if visible.",
        "* Depth error maxima are single silhouette pixels where a grazing ray meets the surface at a very "
        "different depth in the two images (an ear's edge in front of the head); the p99 is the figure to read.",
        "",
        "## Provenance",
        "",
        f"git {d['git']}; {d['machine']['platform']}, {d['machine']['cpus']} CPUs; load average (1, 5, 15 min) "
        f"before {tuple(round(x, 2) for x in d['load']['before'])}, after the builds "
        f"{tuple(round(x, 2) for x in d['load']['after_builds'])}; "
        + ", ".join(f"{k} {v}" for k, v in d["versions"].items() if v) + ".",
        "",
    ]
    return "\n".join(lines)
