"""Markdown report of the cracks study (``docs/benchmarks/cracks.md``) from its JSON document."""

from __future__ import annotations


def _delta(value, base, fmt="{:+d}") -> str:
    if value is None or base is None:
        return "n/a"
    return fmt.format(value - base)


def _g(x, fmt="{:.3g}") -> str:
    return "n/a" if x is None else fmt.format(x)


def _header(data: dict) -> list[str]:
    return [
        "# Cracks study (seed 4.4.1): C0 cracks between leaves of different levels, and three remedies",
        "",
        f"Generated {data['generated']} by `python -m benchmarks.cracks{' --quick' if data['quick'] else ''}`"
        f" at git `{data['git']}` in {data['seconds'] / 60:.1f} min; GL {data['gl'].get('renderer')}"
        f" (real GPU: not needed, the counts are deterministic); versions"
        f" {', '.join(f'{k} {v}' for k, v in data['versions'].items())}.",
        "",
        "**What a crack is.** A finer leaf next to a coarser one has corners on the coarse leaf's face"
        " (T-junctions). Their samples are exact distances, while the coarse leaf interpolates its own corners"
        " there, so the field jumps across the face and the two pieces of the iso-surface do not meet.",
        "",
        "**How it is measured.** Per case: zoomed-in views looking head-on at mesh points within 4 finest cells"
        " of a leaf-level change, seeing 1/8 of the ADF's cube across (32 level-8 cells: 16 px per level-8 cell at"
        " 512², the same zoom at every level), kept only where the sphere march with the bracket rule (the"
        " project's tracer before issue 15) hits *every* pixel (no silhouette, grazing ray or scan hole in view)"
        " and no ray starts inside the solid, so any pixel a tracer or field leaves empty there is a crack. Tracers"
        " (`benchmarks/render/tracers.py`, through the shader search path): **plain** (an edit of the sphere"
        " march, `benchmarks/render/sphere_march.frag.glsl`) hits only when |d − c| < ε (a ray at a crack bounces"
        " across the face until the cap: a hole); **seed** (another edit) uses Algorithm 4.1's signed test"
        " d − c < ε (a sample that lands inside is a hit where it landed); **bracket** is the project's tracer"
        " (`shaders/trace.frag.glsl`, leaf-aware since issue 15), which finds the leaf before a crack clear up to"
        " its exit and the next one below c + ε at its entry and so draws the crack's *wall* (the face between"
        " the pieces): its *walls* are hits where the field is more than ε from c + ε (its hits on a continuous"
        " field have d − c = ε). *Jump*: |fine − coarse|"
        " on every fine-leaf face that borders a coarser leaf, at its corners and 4 random points, kept where the"
        " iso-surface can pass (the smaller |side| ≤ the jump), in finest cells; *gap points*: the two sides"
        " disagree on the sign. Errors: against the exact distance at 50k fresh points (box; band = within two"
        " finest cells of the surface). ε is 0.05 finest cell unless stated.",
    ]


def _remedy_table(case: dict) -> list[str]:
    rem = case["remedies"]
    base = rem["none"]["facts"]
    lines = [
        "| remedy | plain empty px (pinholes) | seed empty px | bracket empty px / walls | jump max / p99 (cells) |"
        " gap points | leaves | stored bytes (Δ) | GPU bytes, grid (Δ) | band max error (Δ) | band rms error |"
        " box max error | exact queries added | seconds |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for label, e in rem.items():
        f = e["facts"]
        lines.append(
            f"| {label} | {e['plain']['empty']} ({e['plain']['pinholes']}) | {e['seed']['empty']} |"
            f" {e['bracket']['empty']} / {e['bracket']['walls']} |"
            f" {f['jump_near_surface_max_cells']:.3g} / {f['jump_near_surface_p99_cells']:.3g} | {f['gap_points']} |"
            f" {f['leaves']} | {f['bytes_stored']} ({_delta(f['bytes_stored'], base['bytes_stored'])}) |"
            f" {f['bytes_gpu_grid']} ({_delta(f['bytes_gpu_grid'], base['bytes_gpu_grid'])}) |"
            f" {_g(f['error_band_max'])} ({_delta(f['error_band_max'], base['error_band_max'], '{:+.2g}')}) |"
            f" {_g(f['error_band_rms'])} | {_g(f['error_box_max'])} | {f['exact_queries_added']} |"
            f" {_g(e['seconds'], '{:.1f}')} |"
        )
    return lines


def _shift(t: dict) -> str:
    """'mean / p99 / max' depth shift of one tracer's frames, finest cells."""
    keys = ("depth_shift_mean_cells", "depth_shift_p99_cells", "depth_shift_max_cells")
    return " / ".join(_g(t.get(k), f) for k, f in zip(keys, ("{:.3f}", "{:.2f}", "{:.2f}"), strict=True))


def _eps_table(case: dict) -> list[str]:
    lines = [
        "| ε (finest cells) | plain empty px (pinholes) | seed empty px | bracket empty px / walls |"
        " depth shift vs default, plain: mean / p99 / max (cells) | seed: mean / p99 / max |",
        "|---|---|---|---|---|---|",
    ]
    for row in case["eps_sweep"]:
        p, s, b = row["plain"], row["seed"], row["bracket"]
        lines.append(
            f"| {row['eps_cells']:g} | {p['empty']} ({p['pinholes']}) | {s['empty']} | {b['empty']} / {b['walls']} |"
            f" {_shift(p)} | {_shift(s)} |"
        )
    return lines


def _case(case: dict) -> list[str]:
    rounds = case.get("split_rounds") or []
    split_txt = ", ".join(f"{r['split']} leaves split" for r in rounds if "split" in r)
    remaining = next((r["remaining"] for r in rounds if "remaining" in r), None)
    lines = [
        "", f"## {case['name']}, {case['kind']}, level {case['max_level']}", "",
        f"{case['views']} clean views at {case['pixels']}²; finest cell {case['finest_cell']:.3g}; error threshold"
        f" {case['error_param']:.3g}. Split rounds: {split_txt or 'none needed'}"
        + (f"; coarse leaves still over ε afterwards: {remaining}." if remaining is not None else "."),
        "",
    ]
    lines += _remedy_table(case) + ["", "ε cover (remedy a) on the original field:", ""] + _eps_table(case)
    if case.get("picture"):
        lines += ["", f"![{case['name']} {case['kind']} L{case['max_level']} cracks]({case['picture']})", "",
                  "The view with the most cracks, cropped around them at full resolution. Top: leaf levels (project"
                  " tracer) | plain tracer,"
                  " empty pixels red | project tracer, walls magenta. Bottom: plain tracer with ε = 0.4 finest"
                  " cell | plain tracer after splitting the crack leaves | plain tracer after constraining the"
                  " T-junctions."]
    return lines


def _summary(cases: list[dict]) -> list[str]:
    lines = ["", "## Summary", "", "Summed over the cases (plain tracer's empty pixels at the default ε; memory and"
             " band-error change against the original ADF):", "",
             "| remedy | plain empty px | seed empty px | bracket walls | stored bytes added | GPU bytes added |"
             " band max error change (finest cells, worst case) |", "|---|---|---|---|---|---|---|"]
    labels = list(cases[0]["remedies"]) if cases else []
    for label in labels:
        es = [(c, c["remedies"][label]) for c in cases]
        pairs = [((c, e), c["remedies"]["none"]["facts"]) for c, e in es]
        d_err = max((e["facts"]["error_band_max"] - b["error_band_max"]) / c["finest_cell"] for (c, e), b in pairs)
        lines.append(
            f"| {label} | {sum(e['plain']['empty'] for _, e in es)} | {sum(e['seed']['empty'] for _, e in es)} |"
            f" {sum(e['bracket']['walls'] for _, e in es)} |"
            f" {sum(e['facts']['bytes_stored'] - b['bytes_stored'] for (_, e), b in pairs)} |"
            f" {sum(e['facts']['bytes_gpu_grid'] - b['bytes_gpu_grid'] for (_, e), b in pairs)} |"
            f" {d_err:+.3f} |"
        )
    eps_rows = {}
    for c in cases:
        for row in c["eps_sweep"]:
            eps_rows.setdefault(row["eps_cells"], []).append(row)
    lines += ["", "| ε cover (finest cells) | plain empty px | seed empty px | bracket walls |"
              " worst mean depth shift, plain (cells) |", "|---|---|---|---|---|"]
    for eps, rows in eps_rows.items():
        shifts = [r["plain"].get("depth_shift_mean_cells") for r in rows]
        shifts = [s for s in shifts if s is not None]
        lines.append(f"| {eps:g} | {sum(r['plain']['empty'] for r in rows)} | {sum(r['seed']['empty'] for r in rows)} |"
                     f" {sum(r['bracket']['walls'] for r in rows)} | {_g(max(shifts) if shifts else None, '{:.3f}')} |")
    return lines


def _findings(cases: list[dict]) -> list[str]:
    """One sentence per remedy, computed from the numbers (so a rerun keeps them true)."""
    if not cases:
        return []
    out = ["", "Findings:", ""]
    base_px = sum(c["remedies"]["none"]["plain"]["empty"] for c in cases)
    walls = sum(c["remedies"]["none"]["bracket"]["walls"] for c in cases)
    seed_shift = max(c["remedies"]["none"]["seed"].get("depth_shift_p99_cells") or 0 for c in cases)
    out.append(f"- Without a remedy the plain tracer leaves {base_px} crack pixels in these views. The project's"
               f" tracer leaves none (it draws {walls} of them as walls), and so does the seed's signed"
               f" test, whose hits land deeper where a step overshot (p99 up to {seed_shift:.2f} finest cells).")
    for label in list(cases[0]["remedies"])[1:]:
        px = sum(c["remedies"][label]["plain"]["empty"] for c in cases)
        stored = [c["remedies"][label]["facts"]["bytes_stored"] / c["remedies"]["none"]["facts"]["bytes_stored"]
                  for c in cases]
        rms = [c["remedies"][label]["facts"]["error_band_rms"] / c["remedies"]["none"]["facts"]["error_band_rms"]
               for c in cases if c["remedies"]["none"]["facts"]["error_band_rms"]]
        worst = [c["remedies"][label]["facts"]["error_band_max"] / c["remedies"]["none"]["facts"]["error_band_max"]
                 for c in cases if c["remedies"]["none"]["facts"]["error_band_max"]]
        verdict = "removes every crack" if px == 0 else f"leaves {px} crack pixels"
        out.append(f"- {label}: {verdict}; stored bytes ×{min(stored):.2f}–{max(stored):.2f}, band rms error"
                   f" ×{min(rms):.2f}–{max(rms):.2f}, band max error ×{min(worst):.2f}–{max(worst):.2f}.")
    for eps in [r["eps_cells"] for r in cases[0]["eps_sweep"]]:
        rows = [next(r for r in c["eps_sweep"] if r["eps_cells"] == eps) for c in cases]
        if sum(r["plain"]["empty"] for r in rows) == 0:
            shift = max(r["plain"].get("depth_shift_p99_cells") or 0 for r in rows)
            mean = max(r["plain"].get("depth_shift_mean_cells") or 0 for r in rows)
            jump = max(c["remedies"]["none"]["facts"]["jump_near_surface_max_cells"] for c in cases)
            out.append(f"- (a) ε cover: ε = {eps:g} finest cell is the smallest swept ε that covers every crack"
                       f" (the largest jump near the surface is {jump:.2f} cells); no bytes, but the hits move towards"
                       f" the eye by {mean:.3f} cells on average, p99 up to {shift:.2f} cells.")
            break
    else:
        out.append("- (a) ε cover: no swept ε covers every crack.")
    return out


def report(data: dict, notes: list[str] | None = None) -> str:
    lines = _header(data) + _summary(data["cases"]) + _findings(data["cases"]) + list(notes or [])
    for case in data["cases"]:
        lines += _case(case)
    return "\n".join(lines) + "\n"
