"""Ray statistics and frame times of traced frames, for the render benchmark.

Frame times on a 2-core machine shared with other work vary by up to 2x from
one minute to the next, so every field of one configuration (three ADF kinds,
two layouts, the dense grid) is timed *round-robin* in one process: round r
draws every field once per view before round r + 1 starts, and each field's
time is the median over rounds. Ratios between fields are then measured under
the same load; their spread over rounds is reported with them.
"""

from __future__ import annotations

import statistics

import numpy as np

#: Three views of different character (Blender axes, Z up): a side, the top, the diagonal.
VIEWS = ("front", "top", "iso")


def cameras(mesh, views=VIEWS) -> dict:
    """view -> camera framing the mesh's bounding box (more pixels on the mesh than the padded ADF cube)."""
    from adf_addon.shading import camera as cam

    lo, hi = mesh.bounds
    return {v: cam.frame_bounds(lo, hi, v, aspect=1.0) for v in views}


def oblique_camera(lo, hi, aspect: float = 1.0):
    """Issue 15's oblique camera on the box [lo, hi]: 35° vertical FOV, looking at the box centre along
    (0.3, -1, 0.4), at 1.05x the distance that fits the bounding sphere, z up."""
    from adf_addon.shading import camera as cam

    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    centre, radius = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
    look = np.array([0.3, -1.0, 0.4]) / np.linalg.norm([0.3, -1.0, 0.4])
    distance = 1.05 * radius / np.sin(np.radians(cam.DEFAULT_FOV_DEG) / 2.0)
    near, far = max(distance - 1.05 * radius, 1e-3 * radius), distance + 1.05 * radius
    return cam.Camera(cam.look_at(centre - distance * look, centre, (0.0, 0.0, 1.0)),
                      cam.perspective(cam.DEFAULT_FOV_DEG, aspect, near, far))


def compare_images(img, ref, adf, eps: float) -> dict:
    """How far one traced frame is from a reference frame of the same camera (the sphere march's, say).

    ``iou``: of the hit masks; ``only_img`` / ``only_ref``: pixels one hits and the other does not;
    ``depth_*_eps``: distance between the two hit points where both hit, in units of eps (along grazing
    rays it exceeds eps where the two stop at different places of the eps band); ``field_max_eps``:
    the largest |d - c| of the reconstructed field at ``img``'s hits (c = 0), in eps: how far a hit is
    from the iso-surface.
    """
    from adf_addon.core import sample
    from adf_addon.gl.metrics import iou

    a, b = img.hit_mask, ref.hit_mask
    both = a & b
    out = {"iou": iou(a, b), "only_img": int((a & ~b).sum()), "only_ref": int((b & ~a).sum())}
    if both.any():
        d = np.linalg.norm(img.hit[both][:, :3].astype(np.float64) - ref.hit[both][:, :3], axis=1) * adf.size / eps
        out.update(depth_mean_eps=float(d.mean()), depth_p99_eps=float(np.percentile(d, 99)),
                   depth_max_eps=float(d.max()), depth_over_2eps=int((d > 2.0).sum()))
    # Hits after one iteration include rays that start inside (drawn at the near plane or box face).
    surface = a & (img.stats[..., 0] > 1)
    if surface.any():
        f = sample(adf, adf.origin + adf.size * img.hit[surface][:, :3].astype(np.float64))
        out["field_max_eps"] = float(np.abs(f).max() / eps)
        out["field_p99_eps"] = float(np.percentile(np.abs(f), 99) / eps)
    return out


def frame_stats(img) -> dict:
    """Ray statistics of one ``TraceImage``.

    Iterations are per ray (the seed's Fig. 4.3 counts hit rays); probes are
    hash/grid texel fetches. ``probes_per_query`` divides by the queries made:
    one per march iteration plus the normal of every hit ray (the shader
    evaluates one gradient there).
    """
    from adf_addon.gl.metrics import trace_metrics

    m = trace_metrics(img.stats)
    traced = img.status > 0
    iters = img.stats[..., 0][traced]
    probes = img.stats[..., 1][traced]
    queries = float(iters.sum()) + m["hit_pixels"]
    return {
        **{k: m[k] for k in ("silhouette_pixels", "mean_iterations_silhouette", "mean_iterations_silhouette_hit",
                             "capped_silhouette", "mean_iterations_interior")},
        "traced_pixels": m["traced_pixels"],
        "hit_pixels": m["hit_pixels"],
        "capped_pixels": m["capped_pixels"],
        "mean_iterations": m["mean_iterations"],
        "mean_iterations_traced": m["mean_iterations_traced"],
        "p99_iterations": float(np.percentile(iters, 99)) if len(iters) else 0.0,
        "max_iterations": m["max_iterations"],
        "probes_per_ray": m["mean_probes"],
        "probes_per_query": float(probes.sum() / queries) if queries else 0.0,
        "max_probes_per_ray": int(probes.max()) if len(probes) else 0,
    }


def measure(renderers: dict, cams: dict, size, rounds: int, settings=None) -> dict:
    """Statistics and round-robin frame times of several fields under the same cameras.

    Args:
        renderers: label -> ``TraceRenderer`` (an ADF pack or the dense grid).
        cams: view -> camera.
        rounds: timed draws per (field, view); the first, untimed frame of each
            warms the driver up (llvmpipe compiles the shader on first use) and
            gives the statistics.

    Returns:
        label -> {"views": {view: {stats..., "frame_seconds": median, "frame_seconds_all": [...]}},
        "frame_seconds": mean over views of the medians, "mean_iterations": ..., ...} (see :func:`aggregate`).
    """
    from adf_addon.shading.trace_settings import TraceSettings

    settings = settings or TraceSettings()
    out = {label: {} for label in renderers}
    for label, r in renderers.items():
        for view, cam in cams.items():
            out[label][view] = frame_stats(r.render(cam, size, settings))
    times = {(label, view): [] for label in renderers for view in cams}
    for _ in range(rounds):
        for view, cam in cams.items():
            for label, r in renderers.items():
                times[label, view].append(r.render(cam, size, settings).gpu_seconds)
    for (label, view), ts in times.items():
        out[label][view]["frame_seconds"] = statistics.median(ts) if ts else None
        out[label][view]["frame_seconds_all"] = ts
    return {label: {"views": views, **aggregate(views)} for label, views in out.items()}


def aggregate(views: dict) -> dict:
    """Means over views (iterations, probes, frame time) and worst cases (max, capped total)."""
    v = list(views.values())

    def mean(key):
        values = [x[key] for x in v if x.get(key) is not None]
        return float(np.mean(values)) if values else None

    return {
        "mean_iterations": mean("mean_iterations"),
        "mean_iterations_traced": mean("mean_iterations_traced"),
        "p99_iterations": max(x["p99_iterations"] for x in v),
        "max_iterations": max(x["max_iterations"] for x in v),
        "capped_pixels": int(sum(x["capped_pixels"] for x in v)),
        "hit_pixels": int(sum(x["hit_pixels"] for x in v)),
        "traced_pixels": int(sum(x["traced_pixels"] for x in v)),
        "probes_per_ray": mean("probes_per_ray"),
        "probes_per_query": mean("probes_per_query"),
        "max_probes_per_ray": max(x["max_probes_per_ray"] for x in v),
        "frame_seconds": mean("frame_seconds"),
        "mean_iterations_silhouette": mean("mean_iterations_silhouette"),
        "mean_iterations_silhouette_hit": mean("mean_iterations_silhouette_hit"),
        "mean_iterations_interior": mean("mean_iterations_interior"),
        "capped_silhouette": int(sum(x.get("capped_silhouette", 0) for x in v)),
    }


def ratio_spread(a_times: dict, b_times: dict) -> dict:
    """Per-round ratios a/b of two fields' frame times (view -> list of seconds, same rounds).

    Returns the median ratio over all (view, round) pairs and its min / max:
    how much the load moved the ratio during the run.
    """
    ratios = [x / y for view in a_times for x, y in zip(a_times[view], b_times[view], strict=True) if x and y]
    if not ratios:
        return {"median": None, "min": None, "max": None}
    return {"median": float(statistics.median(ratios)), "min": float(min(ratios)), "max": float(max(ratios))}


def per_view_times(entry: dict) -> dict:
    """view -> list of round times of one measured field (an entry of :func:`measure`)."""
    return {view: e["frame_seconds_all"] for view, e in entry["views"].items()}
