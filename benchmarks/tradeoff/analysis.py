"""Numbers derived from the trade-off rows: metrics, Pareto fronts, recommendations, seed-claim ratios.

Pure functions over the JSON document of ``benchmarks.tradeoff``,
shared by the report, the plots and the tests. Errors are *band max* errors
(fresh random points within two finest cells of the surface: what a render of
the surface shows) relative to the mesh's size (its largest bounding-box
extent), unless a name says otherwise.
"""

from __future__ import annotations

import statistics

#: Typical targets: name -> band max error as a fraction of the mesh's size.
#: "preview": about a pixel when the object spans 200 pixels.
TARGETS = {"preview": 5e-3, "0.1% of size": 1e-3, "0.01% of size": 1e-4}
MiB = 1024.0 * 1024.0


def build_seconds(row: dict) -> float:
    """A row's build from the mesh: the build's wall time plus its distance trees' (the peers' times include
    theirs)."""
    return row["build_wall_seconds"] + float((row.get("seconds") or {}).get("distance_tree") or 0.0)


def fastest_meeting(rows: list[dict], name: str, error_abs: float, measure: str = "max") -> dict | None:
    """Our fastest build (:func:`build_seconds`) of mesh ``name`` whose band error ``measure`` (``max`` or ``rms``,
    mesh units) is at most ``error_abs``."""
    ok = [r for r in measured(rows) if r["name"] == name and r["error"]["band"].get(measure) is not None
          and r["error"]["band"][measure] <= error_abs]
    return min(ok, key=build_seconds) if ok else None


def band_max(row: dict) -> float | None:
    """Band max error relative to the mesh size."""
    e = (row.get("error") or {}).get("band", {}).get("max")
    return None if e is None else e / row["extent"]


def gpu_bytes(row: dict) -> int:
    """GPU texture bytes of the preview: the ``grid`` layout without the optional normal texture; dense: its grid."""
    gpu = row["gpu"]
    if "dense" in gpu:
        return gpu["dense"]["bytes"]["total"]
    b = gpu["grid"]["bytes"]
    return b["total"] - b.get("adf_normals", 0) + 16  # the 1-texel dummy normal texture stays


def brick_gpu_bytes(row: dict) -> int:
    """GPU bytes of the row's ADF in the ``brick`` layout (the add-on's default since the sweep ran),
    without normals: exact, from the octree counts the row kept (``gpu.bricks.layout_bytes``)."""
    from adf_addon.gpu.bricks import layout_bytes

    return layout_bytes(row["max_level"], row["cells_per_level"], row["leaves_per_level"])


def default_gpu_bytes(row: dict) -> int:
    """GPU bytes of the layout the add-on stores (``auto``: ``brick`` unless ``grid`` is smaller)."""
    return min(brick_gpu_bytes(row), gpu_bytes(row))


def frame_seconds(row: dict, key: str = "trace") -> float | None:
    """Mean over the three views of the median frame time (``trace``: grid layout, gradient normals)."""
    return ((row.get("render") or {}).get(key) or {}).get("frame_seconds")


METRICS = {
    "memory": ("GPU memory (MiB)", lambda r: gpu_bytes(r) / MiB),
    "build": ("build time incl. distance trees (s)", lambda r: build_seconds(r)),
    "frame": ("frame time (ms, llvmpipe)", lambda r: 1e3 * frame_seconds(r) if frame_seconds(r) else None),
}


def measured(rows: list[dict]) -> list[dict]:
    """Rows that were built (not copies of an identical ADF)."""
    return [r for r in rows if "duplicate_of" not in r]


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats on both coordinates (both minimised), by cost."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], float("inf")
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def front_rows(rows: list[dict], metric: str) -> list[dict]:
    """The Pareto-optimal rows of ``rows`` for (``metric``, band max error)."""
    fn = METRICS[metric][1]
    usable = [r for r in rows if fn(r) is not None and band_max(r) is not None]
    pts = [(fn(r), band_max(r)) for r in usable]
    return [usable[i] for i in pareto(pts)]


def names(data: dict) -> list[str]:
    return list(dict.fromkeys(r["name"] for r in data["rows"]))


def of(rows: list[dict], **match) -> list[dict]:
    return [r for r in rows if all(r.get(k) == v for k, v in match.items())]


def cheapest_meeting(rows: list[dict], target: float) -> dict | None:
    """The row of least GPU memory whose band max error is <= target (relative to size)."""
    ok = [r for r in measured(rows) if band_max(r) is not None and band_max(r) <= target]
    return min(ok, key=lambda r: (gpu_bytes(r), r["build_wall_seconds"])) if ok else None


def recommendation(data: dict, target: float) -> dict:
    """One setting (kind, max level, relative threshold) for a target, across meshes.

    The setting meeting the target on the most meshes (a setting skipped by
    the caps on some mesh counts as not meeting it there); of these the one
    with the least median GPU memory over the meshes it was measured on.
    """
    rows = data["rows"]
    meshes = names(data)
    settings = {}
    for r in rows:
        settings.setdefault((r["kind"], r["max_level"], r["relative_error"]), {})[r["name"]] = r
    best = None
    for (kind, level, rel), per in settings.items():
        met = [n for n, r in per.items() if band_max(r) is not None and band_max(r) <= target]
        score = (-len(met), statistics.median(gpu_bytes(r) for r in per.values()))
        if best is None or score < best[0]:
            best = (score, dict(kind=kind, max_level=level, relative_error=rel, met=met, measured=len(per),
                                meshes=len(meshes), median_gpu_mib=score[1] / MiB,
                                median_build_s=statistics.median(r["build_wall_seconds"] for r in per.values())))
    return best[1] if best else {}


def front_kinds(data: dict, metric: str = "memory") -> dict:
    """kind -> number of Pareto-optimal configurations (all meshes) for (metric, band max error)."""
    out = {}
    for name in names(data):
        for r in front_rows(measured(of(data["rows"], name=name)), metric):
            out[r["kind"]] = out.get(r["kind"], 0) + 1
    return out


def cheapest_kinds(data: dict) -> dict:
    """kind -> how often it is the cheapest configuration meeting a target (over meshes and targets)."""
    out = {}
    for name in names(data):
        for target in TARGETS.values():
            r = cheapest_meeting(of(data["rows"], name=name), target)
            if r:
                out[r["kind"]] = out.get(r["kind"], 0) + 1
    return out


def _pairs(rows: list[dict], a: str, b: str):
    """(a-row, b-row) of the same mesh, level and threshold, both built."""
    index = {(r["name"], r["max_level"], r["relative_error"]): r for r in measured(rows) if r["kind"] == b}
    for r in measured(rows):
        if r["kind"] == a:
            other = index.get((r["name"], r["max_level"], r["relative_error"]))
            if other:
                yield r, other


def surface_vs_boundary(rows: list[dict]) -> list[dict]:
    """Per mesh: ratios surface / boundary of cells, frame time and iterations over matching configurations."""
    per = {}
    for s, b in _pairs(rows, "surface", "boundary"):
        d = per.setdefault(s["name"], {"cells": [], "frame": [], "frame_hash": [], "iterations": []})
        d["cells"].append(s["cells"] / b["cells"])
        for key, trace in (("frame", "trace"), ("frame_hash", "trace_hash")):
            fs, fb = frame_seconds(s, trace), frame_seconds(b, trace)
            if fs and fb:
                d[key].append(fs / fb)
        its, itb = s["render"]["trace"]["mean_iterations"], b["render"]["trace"]["mean_iterations"]
        if its and itb:
            d["iterations"].append(its / itb)
    out = []
    for name, d in per.items():
        entry = {"name": name, "pairs": len(d["cells"])}
        for key, values in d.items():
            entry[key] = summary(values)
        out.append(entry)
    return out


def summary(values: list[float]) -> dict | None:
    if not values:
        return None
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def all_ratios(rows: list[dict], key: str) -> dict | None:
    """Summary of one surface/boundary ratio over every matching pair of every mesh."""
    values = []
    for s, b in _pairs(rows, "surface", "boundary"):
        if key == "cells":
            values.append(s["cells"] / b["cells"])
        elif key == "iterations":
            values.append(s["render"]["trace"]["mean_iterations"] / b["render"]["trace"]["mean_iterations"])
        else:
            fs, fb = frame_seconds(s, key), frame_seconds(b, key)
            if fs and fb:
                values.append(fs / fb)
    return summary(values)


def equal_error_adf(rows: list[dict], name: str, error_abs: float) -> dict | None:
    """Our cheapest ADF (stored bytes) of mesh ``name`` whose band max error (mesh units) is <= ``error_abs``."""
    ok = [r for r in measured(rows) if r["name"] == name and r["error"]["band"]["max"] is not None
          and r["error"]["band"]["max"] <= error_abs]
    return min(ok, key=lambda r: r["bytes_total"]) if ok else None


def peer_error(data: dict, name: str, level: int) -> tuple[float | None, str]:
    """Band max error (mesh units) a grid of exact samples at ``level`` has: the dense grid's if measured,
    else that of our finest-threshold boundary ADF of that level (which refines every surface cell to it)."""
    d = of(data["dense"], name=name, max_level=level)
    if d:
        return d[0]["error"]["band"]["max"], "dense grid"
    b = of(data["rows"], name=name, kind="boundary", max_level=level)
    if b:
        finest = min(b, key=lambda r: r["relative_error"])
        return finest["error"]["band"]["max"], "boundary ADF, finest threshold"
    return None, "not measured"
