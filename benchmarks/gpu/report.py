"""``docs/benchmarks/gpu.md``: frame times on a real GPU, with llvmpipe's for the same work beside them."""

from __future__ import annotations

import statistics

from ..render.measure import per_view_times, ratio_spread

SPHERE = "surface/grid/sphere"
HOW_TO = [
    "How to run it on a machine with a GPU (a few minutes of GPU time; nothing is built there):",
    "",
    "1. Here, once per commit: `python -m benchmarks.gpu --prepare` (builds the ADFs into the git-ignored"
    " `benchmarks/gpu/cache/`), then `python -m benchmarks.gpu` (the llvmpipe reference, writes"
    " `docs/benchmarks/gpu-llvmpipe.json`; commit it).",
    "2. There, with `benchmarks/gpu/cache` carried along and a GL driver reachable through EGL (moderngl's"
    " `egl` backend; `ADF_GL_BACKEND` picks another): `python -m benchmarks.gpu`. It writes"
    " `docs/benchmarks/gpu-run.json` and this file; bring both back.",
]


def _ms(seconds) -> str:
    return "n/a" if seconds is None else f"{1000 * seconds:.2f}"


def _rows(doc: dict | None) -> dict:
    """(mesh, level, field label) -> field entry of a run document."""
    if not doc:
        return {}
    return {(r["name"], r["max_level"], label): e for r in doc["rows"] for label, e in r["fields"].items()}


def _identity(doc: dict) -> str:
    gl, smi = doc.get("gl") or {}, doc.get("nvidia_smi") or {}
    parts = [f"GL renderer {gl.get('renderer')}", f"version {gl.get('version')}", f"vendor {gl.get('vendor')}"]
    if smi:
        parts.append(f"nvidia-smi: {smi.get('name')}, driver {smi.get('driver')}, {smi.get('memory')}")
    return "; ".join(parts)


def _header(doc: dict, what: str) -> str:
    plan = doc["plan"]
    return (f"{what}: generated {doc['generated']} at git `{doc['git']}` (shaders + ADFs fingerprint"
            f" `{doc['fingerprint']}`) on {doc['machine']['platform']} ({doc['machine']['cpus']} CPUs);"
            f" {_identity(doc)}; {plan['width']} × {plan['height']} pixels, views {', '.join(plan['views'])},"
            f" {doc['rounds']} timed round(s) per field and view, {doc['seconds'] / 60:.1f} min.")


def _speedup(row_fields: dict, a: str, b: str) -> str:
    if a not in row_fields or b not in row_fields:
        return "n/a"
    r = ratio_spread(per_view_times(row_fields[a]), per_view_times(row_fields[b]))
    return "n/a" if r["median"] is None else f"{r['median']:.2f}"


def report(gpu: dict | None, reference: dict | None, quick: bool = False) -> str:
    """The markdown of gpu.md from a GPU run document and the llvmpipe reference (either may be missing)."""
    lines = ["# Render benchmark on a GPU (1920 × 1080)" + (" — quick" if quick else ""), ""]
    main = gpu or reference
    if gpu is None:
        lines += ["**No GPU run yet**: no machine with a GPU was available when this was written, so only the llvmpipe"
                  " reference below exists; the GPU columns fill in once `python -m benchmarks.gpu` has run on one.",
                  ""]
    if main is None:
        return "\n".join(lines + HOW_TO) + "\n"
    if gpu is not None:
        lines += [_header(gpu, "GPU run"), ""]
    if reference is not None:
        lines += [_header(reference, "llvmpipe reference"), ""]
    same = gpu is not None and reference is not None and gpu["fingerprint"] == reference["fingerprint"]
    if gpu is not None and reference is not None and not same:
        lines += ["**The two runs traced different shaders or ADFs** (fingerprints differ): the llvmpipe column is"
                  " shown but no ratio is formed.", ""]
    ref_rows = _rows(reference)
    lines += [
        "Frame time: median over rounds of a `finish()`-bracketed draw, mean over the views. *ratio*: llvmpipe ms /"
        " GPU ms for the same field (same shaders, same ADF files). *leaf / sphere*: per-round frame-time speed-up of"
        " the project's leaf-aware tracer over the sphere march it replaced (surface ADF, `grid`).",
        "",
        "| mesh | kind | L | layout | leaves | GPU MiB | iterations hit | GPU ms | llvmpipe ms | ratio |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    ratios = []
    for row in main["rows"]:
        for label, e in row["fields"].items():
            kind, layout = label.split("/", 1)
            ref = ref_rows.get((row["name"], row["max_level"], label))
            gpu_ms = e["frame_seconds"] if gpu is not None else None
            ref_ms = ref["frame_seconds"] if ref else None
            ratio = "n/a"
            if same and gpu_ms and ref_ms:
                ratios.append(ref_ms / gpu_ms)
                ratio = f"{ref_ms / gpu_ms:.0f}×"
            layout_txt = "grid, sphere march" if label == SPHERE else layout
            lines.append(
                f"| {row['name']} | {kind} | {row['max_level']} | {layout_txt} | {row['adfs'][kind]['leaves']} |"
                f" {e['gpu_bytes'] / 2**20:.1f} | {e['mean_iterations']:.2f} | {_ms(gpu_ms)} | {_ms(ref_ms)} |"
                f" {ratio} |")
    lines += ["", "| mesh | L | leaf / sphere speed-up, GPU | llvmpipe | grid / hash speed-up (surface), GPU |"
              " llvmpipe |", "|---|---|---|---|---|---|"]
    ref_by_row = {(r["name"], r["max_level"]): r["fields"] for r in (reference or {}).get("rows", [])}
    for row in main["rows"]:
        f_gpu = row["fields"] if gpu is not None else {}
        f_ref = ref_by_row.get((row["name"], row["max_level"]), {})
        lines.append(f"| {row['name']} | {row['max_level']} | {_speedup(f_gpu, SPHERE, 'surface/grid')} |"
                     f" {_speedup(f_ref, SPHERE, 'surface/grid')} | {_speedup(f_gpu, 'surface/hash', 'surface/grid')} |"
                     f" {_speedup(f_ref, 'surface/hash', 'surface/grid')} |")
    if ratios:
        lines += ["", f"llvmpipe / GPU frame time: median {statistics.median(ratios):.0f}× (fields"
                  f" {min(ratios):.0f}–{max(ratios):.0f}×)."]
    return "\n".join(lines + [""] + HOW_TO) + "\n"
