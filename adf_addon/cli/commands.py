"""The build, sample and stats subcommands (pure core, no GL, no bpy)."""

from __future__ import annotations

import os

import numpy as np

from ..core import BuildParams, Mesh, SignedDistance, sample, storage
from ..core.build import check_tree_budget
from ..core.errors import ADFError, ParameterError
from ..core.sampling import gradient
from ..core.stats import measure_error, summary
from ..planning import planned_build
from .demo_shapes import demo_mesh
from .progress import ProgressBar


def load_mesh(spec: str) -> Mesh:
    """A mesh file path, or ``demo:NAME`` for a built-in generated shape."""
    if spec.startswith("demo:"):
        return demo_mesh(spec[5:])
    return Mesh.from_file(spec)


def build_command(args) -> dict | None:
    if args.error_points < 0:
        raise ParameterError(f"--error-points must be >= 0, got {args.error_points}")
    mesh = load_mesh(args.mesh)
    kwargs = dict(
        kind=args.kind,
        max_level=args.max_level,
        error=args.error,
        target_error=args.target_error,
        surface_tolerance=args.surface_tolerance,
        crack_free=args.crack_free,
        thickness=getattr(args, "thickness", None),
    )
    if args.max_memory is not None:
        kwargs["max_memory_mb"] = args.max_memory
    params = BuildParams(**kwargs)
    _check_writable(args.output)
    check_tree_budget(len(mesh.faces), params)
    bar = ProgressBar()
    distance = SignedDistance(mesh)
    try:
        keep = getattr(args, "keep_source", False)
        if getattr(args, "progressive", False):
            adf = _progressive(mesh, params, distance, bar, args.error_points, keep)
        else:
            adf = planned_build(mesh, params, progress=bar, distance=distance, keep_source=keep)
        if args.error_points:
            bar("measure", 0.0)
            adf.info["error"] = measure_error(adf, distance, n_points=args.error_points)
    finally:
        bar.close()
    storage.save(adf, args.output)
    stats = summary(adf)
    if adf.info.get("progressive"):
        stats["progressive"] = adf.info["progressive"]
    if args.json:
        return stats
    print(format_stats(stats))
    return None


#: Fresh points of the error measured at each coarse level of a progressive build (the last gets --error-points).
PROGRESSIVE_ERROR_POINTS = 20_000


def _progressive(mesh, params, distance, bar, error_points: int, keep_source: bool = False):
    """``build --progressive``: one JSON line per landed level on stdout, the last level's ADF returned."""
    import json

    from ..planning.progressive import progressive_build

    def landed(level, adf, seconds):
        line = {"level": level, "seconds": round(seconds, 4), "leaves": adf.leaf_count}
        if error_points:
            err = measure_error(adf, distance, n_points=min(error_points, PROGRESSIVE_ERROR_POINTS))
            line["error"] = {"band_max": err["band"]["max"], "box_max": err["box"]["max"],
                             "points": err["band"]["points"]}
        print(json.dumps(line), flush=True)  # stdout; the progress bar is on stderr

    return progressive_build(mesh, params, landed, progress=bar, distance=distance, keep_source=keep_source)


def rebuild_command(args) -> dict | None:
    """``rebuild PREVIOUS.npz MESH -o OUT.npz``: the edited mesh's ADF with PREVIOUS's settings (core/rebuild.py)."""
    from ..core.rebuild import rebuild

    previous = storage.load(args.previous)
    if previous.source is None:
        raise ParameterError(
            f"{args.previous} does not hold the mesh it was built from: build it with --keep-source"
            " (or rebuild a file written by rebuild, which always keeps it)")
    mesh = load_mesh(args.mesh)
    _check_writable(args.output)
    check_tree_budget(len(mesh.faces), BuildParams(**previous.params))
    bar = ProgressBar()
    try:
        adf = rebuild(previous, mesh, progress=bar)
        if args.error_points:
            bar("measure", 0.0)
            adf.info["error"] = measure_error(adf, SignedDistance(mesh), n_points=args.error_points)
    finally:
        bar.close()
    storage.save(adf, args.output)
    stats = summary(adf)
    facts = adf.info["rebuild"]
    if args.json:
        # The two figures at the top level: the rebuild's wall time and the exact queries it made
        # (the builder's phase times stay under "phase_seconds").
        stats["phase_seconds"] = stats.pop("seconds")
        return {**stats, "rebuild": facts, "seconds": facts["seconds"], "cells_resampled": facts["resampled_queries"]}
    print(format_stats(stats))
    how = "incremental" if facts["incremental"] else f"full ({facts['reason']})"
    print(f"rebuild: {how}, {facts['resampled_queries']:,} exact queries, {facts['seconds']:.2f} s")
    return None


def sample_command(args) -> None:
    adf = storage.load(args.adf)
    points = _load_points(args.points)
    _check_writable(args.output)
    if args.gpu:
        from ..gl.gpu_sample import gpu_sample

        distances, gradients = gpu_sample(adf, points)
        out = gradients if args.gradient else distances
    else:
        out = gradient(adf, points) if args.gradient else sample(adf, points)
    np.save(args.output, out)


def stats_command(args) -> dict | None:
    adf = storage.load(args.adf)
    stats = summary(adf)
    stats.update(gpu_stats(adf))
    if args.json:
        return stats
    print(format_stats(stats))
    return None


def gpu_stats(adf) -> dict:
    """``gpu_bytes`` of the default GPU layout (what the Blender add-on stores: ``pack``'s ``auto``), without
    and with normals."""
    from ..gpu.bricks import layout_bytes
    from ..gpu.pack import choose_layout, pack

    layout = choose_layout(adf)
    if layout == "brick":  # exact from the counts, no packing
        counts = (adf.max_level, adf.cells_per_level(), adf.leaves_per_level())
        plain, with_normals = layout_bytes(*counts), layout_bytes(*counts, normals=True)
    else:
        plain = pack(adf, layout=layout).bytes["total"]
        with_normals = pack(adf, layout=layout, normals=True).bytes["total"]
    return {"gpu_layout": layout, "gpu_bytes": plain, "gpu_bytes_per_leaf": plain / adf.leaf_count,
            "gpu_bytes_with_normals": with_normals}


def format_stats(s: dict) -> str:
    """Human-readable multi-line stats."""
    lines = [
        f"kind             {s['kind']}",
        f"max level        {s['max_level']} (reached {s['level_reached']})",
        f"domain           origin {s['domain']['origin']}, size {s['domain']['size']:.6g}",
        f"cells            {s['cells']}  per level {s['cells_per_level']}",
        f"leaves           {s['leaves']}  per level {s['leaves_per_level']}",
        f"samples          {s['samples']}",
        f"stored bytes     {s['bytes_total']} ({100 * s['fraction_of_dense']:.2f}% of a dense float32 grid)",
        f"resident bytes   {s['bytes_resident']}",
    ]
    if s.get("gpu_bytes") is not None:
        lines.append(f"GPU bytes        {s['gpu_bytes']} ({s['gpu_bytes_per_leaf']:.1f} per leaf,"
                     f" {s['gpu_layout']} layout; {s['gpu_bytes_with_normals']} with smooth normals)")
    if s.get("build_seconds") is not None:
        secs = ", ".join(f"{k} {v:.3f}" for k, v in s["seconds"].items())
        lines.append(f"build seconds    {secs}")
    if s.get("budget_limited"):
        lines.append("budget           refinement stopped by the memory budget")
    if s.get("max_error") is not None:
        err = s["error"]
        lines.append(
            f"error (box)      max {s['max_error']:.3g}, rms {s['rms_error']:.3g}, p99 {err['box']['p99']:.3g}"
        )
        if err["band"]["max"] is not None:
            lines.append(f"error (band)     max {err['band']['max']:.3g}, rms {err['band']['rms']:.3g}")
        if err.get("relative_max") is not None:
            lines.append(f"relative error   max {err['relative_max']:.3g} outside surface cells")
        if err.get("relative_max_at_max_level") is not None:
            lines.append(
                f"                 max {err['relative_max_at_max_level']:.3g} in max-level leaves"
                f" ({s.get('surface_stopped_by_max_level') or 0} wanted a deeper level)"
            )
    if s.get("crack_free"):
        c = s["crack_free"]
        lines.append(
            f"crack-free       {c['t_junctions']} T-junction samples constrained (largest move {c['max_change']:.3g})"
        )
    sheets = s.get("sheets")
    if sheets and sheets.get("faces"):
        where = "; ".join(
            f"{p['faces']} faces in [{', '.join(f'{x:.3g}' for x in p['bounds'][0])}] .. "
            f"[{', '.join(f'{x:.3g}' for x in p['bounds'][1])}]" for p in sheets["largest_parts"][:3]
        )
        lines.append(
            f"sheets           {sheets['faces']} triangles ({100 * sheets['area_fraction']:.3g}% of the area,"
            f" {sheets['parts']} parts) given a shell {sheets['thickness']:.3g} thick"
            f" ({sheets.get('sheet_leaves', 0)} sheet leaves, {sheets.get('rim_leaves', 0)} rim leaves): {where}"
        )
    elif sheets is not None:
        lines.append(f"sheets           none found (shell thickness {sheets['thickness']:.3g})")
    unmet = s.get("threshold_unmet")
    if unmet and unmet.get("leaves"):
        lines.append(
            f"threshold        not promised in {unmet['leaves']} max-level leaves"
            f" ({100 * unmet['volume_fraction']:.3g}%"
            f" of the cube; {unmet.get('likely_missed_leaves', 0)} predicted above it), predicted error up to"
            f" {unmet['max_predicted_error']:.3g}"
        )
    plan = s.get("plan")
    if plan:
        lines.append(f"target error     {plan['target_error']:.3g} ({plan['measured_as']})")
        if plan.get("model") == "tradeoff_model":
            lines.append(
                f"model picked     level {plan['max_level']}, threshold {plan['error']:.3g}: predicted error"
                f" {plan['predicted_error']:.3g}, {plan['predicted_bytes']} bytes resident"
                f" ({'meets' if plan['meets_target'] else 'misses'} the target; probes {plan['probe_seconds']:.1f} s)"
            )
            if plan.get("cheaper_kind"):
                lines.append(f"                 a {plan['cheaper_kind']} ADF is predicted to meet it with less memory")
        else:
            lines.append(f"threshold        {plan['error']:.3g} (global ADFs are not modelled)")
    for warning in s.get("warnings") or []:
        lines.append(f"warning          {warning}")
    return "\n".join(lines)


def _load_points(path: str) -> np.ndarray:
    if not os.path.isfile(path):
        raise ADFError(f"points file not found: {path}")
    try:
        pts = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise ADFError(f"cannot read points from {path}: {exc}") from None
    if pts.ndim != 2 or pts.shape[1] != 3 or pts.dtype.kind not in "fiu":
        raise ADFError(f"points must be a numeric (N, 3) array, got {pts.dtype}{list(pts.shape)}")
    if not np.all(np.isfinite(pts)):
        raise ADFError("points contain NaN or infinite coordinates")
    return pts.astype(np.float64)


def _check_writable(path: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ADFError(f"output folder does not exist: {folder}")
    if not os.access(folder, os.W_OK):
        raise ADFError(f"output folder is not writable: {folder}")
