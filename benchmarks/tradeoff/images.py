"""Image metrics of one field (an ADF or the dense-grid peer) against the rasterised mesh.

For each of three views framing the mesh, the field is sphere-traced by
``adf_addon.gl.renderer.TraceRenderer`` and the mesh rasterised by
``adf_addon.gl.mesh_raster.MeshRasterizer`` with the same camera; per view:

* trace cost: iterations (mean over hit rays, p99 and max over traced rays),
  capped rays, probes per query, frame time (median of finish()-bracketed
  draws; Mesa llvmpipe here, i.e. the CPU, so it is a relative number);
* silhouette IoU of the hit masks and the depth error (distance between the
  two surface points of a pixel) where both hit;
* normal-angle error of the gradient and the smooth normals at the traced
  hit points, against the mesh's face normal at the closest point (the
  direction of the exact distance gradient there) and against its
  interpolated vertex normal (what smooth-shaded meshes show). Both are
  oriented towards the eye first, so open meshes seen from inside compare.

The normals are evaluated in numpy (``core.gradient``, ``gpu.smooth_normal``:
the references the GLSL is tested against) at the GPU's float32 hit points,
so the angles are not limited by the 8-bit ``normals`` view mode.
"""

from __future__ import annotations

import numpy as np

#: Three views of different character: a side, the top and the diagonal (Blender axes, Z up).
VIEWS = ("front", "top", "iso")
#: Frame-time draws per render; the reported time is their median.
TIMING_DRAWS = 3


def cameras(mesh, views=VIEWS) -> dict:
    """view -> Camera framing the mesh's bounding box (not the padded ADF cube: more pixels on the mesh)."""
    from adf_addon.shading import camera as cam

    lo, hi = mesh.bounds
    return {v: cam.frame_bounds(lo, hi, v, aspect=1.0) for v in views}


class Reference:
    """The mesh rasterised once per view, plus closest-point normals for any point set."""

    def __init__(self, mesh, origin, size: float, cams: dict, pixels: int):
        from adf_addon.gl.mesh_raster import MeshRasterizer, vertex_normals

        self.mesh, self.origin, self.size = mesh, np.asarray(origin, float), float(size)
        v, f = mesh.vertices, mesh.faces
        face_n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
        self.face_normals = face_n / np.maximum(np.linalg.norm(face_n, axis=1, keepdims=True), 1e-300)
        self.vertex_normals = vertex_normals(v, f)
        raster = MeshRasterizer(v, f, origin, size)
        try:
            self.images = {name: raster.render(c, (pixels, pixels)) for name, c in cams.items()}
        finally:
            raster.release()

    def normals_at(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(face normal, interpolated vertex normal) of the closest mesh point to each of (M, 3) points."""
        import igl

        v, f = self.mesh.vertices, self.mesh.faces
        _, tri, closest = igl.point_mesh_squared_distance(points, v, f)
        tri = np.asarray(tri, dtype=np.int64).reshape(-1)
        a, b, c = (np.ascontiguousarray(v[f[tri, k]]) for k in range(3))
        bary = igl.barycentric_coordinates(np.ascontiguousarray(closest, dtype=np.float64), a, b, c)
        vn = np.einsum("mk,mkj->mj", bary, self.vertex_normals[f[tri]])
        return self.face_normals[tri], _unit(vn)


def _unit(n: np.ndarray) -> np.ndarray:
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)


def _angles_deg(a: np.ndarray, b: np.ndarray, to_eye: np.ndarray) -> np.ndarray:
    """Angles between unit normals a and b after orienting both towards the eye."""
    a = np.where((np.einsum("ij,ij->i", a, to_eye) < 0)[:, None], -a, a)
    b = np.where((np.einsum("ij,ij->i", b, to_eye) < 0)[:, None], -b, b)
    return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0)))


def _stats(x: np.ndarray) -> dict:
    if len(x) == 0:
        return {"mean": None, "p99": None, "max": None}
    return {"mean": float(x.mean()), "p99": float(np.percentile(x, 99)), "max": float(x.max())}


def trace_cost(img) -> dict:
    """Ray statistics of one traced frame (``TraceImage``)."""
    from adf_addon.gl.metrics import trace_metrics

    m = trace_metrics(img.stats)
    status = img.status
    traced = status > 0
    iters = img.stats[..., 0][traced]
    probes = img.stats[..., 1][traced]
    # Each hit pixel evaluates one normal: one more query than its march iterations.
    queries = iters.sum() + int(img.hit_mask.sum())
    return {
        "hit_pixels": m["hit_pixels"],
        "traced_pixels": m["traced_pixels"],
        "capped_pixels": m["capped_pixels"],
        "mean_iterations": m["mean_iterations"],
        "mean_iterations_traced": m["mean_iterations_traced"],
        "p99_iterations": float(np.percentile(iters, 99)) if len(iters) else 0.0,
        "max_iterations": m["max_iterations"],
        "probes_per_query": float(probes.sum() / queries) if queries else 0.0,
        "frame_seconds": img.gpu_seconds,
    }


def _view_metrics(field, ref: Reference, view: str, cam, img, normal_fns: dict) -> dict:
    """Accuracy of one traced view against the reference raster of the same camera."""
    from adf_addon.gl.metrics import depth_error, iou
    from adf_addon.shading import camera as cam_mod

    mesh_img = ref.images[view]
    both = img.hit_mask & mesh_img.mask
    out = {
        "silhouette_iou": iou(img.hit_mask, mesh_img.mask),
        "mesh_pixels": int(mesh_img.mask.sum()),
        "depth_error": depth_error(img.hit, mesh_img.hit, both, field.size),
    }
    hits = img.hit_mask
    points = field.origin + field.size * img.hit[hits][:, :3].astype(np.float64)
    _, dirs = cam_mod.pixel_rays(cam, (img.hit.shape[1], img.hit.shape[0]))
    to_eye = -dirs[hits]
    normals = {}
    if len(points):
        face_n, vert_n = ref.normals_at(points)
        for name, fn in normal_fns.items():
            n = _unit(fn(points))
            normals[name] = {"face": _stats(_angles_deg(n, face_n, to_eye)),
                             "vertex": _stats(_angles_deg(n, vert_n, to_eye))}
    out["normal_deg"] = normals
    return out


def measure(field, renderer, ref: Reference, cams: dict, pixels: int, normal_fns: dict,
            extra_renderers: dict | None = None) -> dict:
    """Trace every view and compare it with the reference.

    Args:
        field: the ADF (or a dense-grid stand-in with ``origin``, ``size``, ``kind``, ``finest_cell``).
        renderer: a ``TraceRenderer`` of the field whose pack has smooth normals if ``smooth`` is asked.
        normal_fns: normal name (``gradient``, ``smooth``) -> f((M, 3) mesh points) -> (M, 3) normals.
        extra_renderers: label -> renderer of the same field with another layout; only its trace cost
            (gradient normals) is recorded, e.g. the seed's ``hash`` layout.

    Returns:
        ``{"views": {view: {...}}, "trace": {...}, "image": {...}}`` with per-view numbers and
        their aggregate over views (means, worst case for maxima).
    """
    from adf_addon.shading.trace_settings import TraceSettings

    views = {}
    for view, cam in cams.items():
        size = (pixels, pixels)
        entry = {}
        grad = renderer.render(cam, size, TraceSettings(normals="gradient"), timing_repeats=TIMING_DRAWS - 1)
        entry["trace"] = trace_cost(grad)
        if "smooth" in normal_fns:
            smooth = renderer.render(cam, size, TraceSettings(normals="smooth"), timing_repeats=TIMING_DRAWS - 1)
            entry["trace_smooth"] = trace_cost(smooth)
        for label, other in (extra_renderers or {}).items():
            img = other.render(cam, size, TraceSettings(normals="gradient"), timing_repeats=TIMING_DRAWS - 1)
            entry[f"trace_{label}"] = trace_cost(img)
        entry.update(_view_metrics(field, ref, view, cam, grad, normal_fns))
        views[view] = entry
    return {"views": views, **aggregate(views)}


def _mean(values):
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def _max(values):
    values = [v for v in values if v is not None]
    return float(np.max(values)) if values else None


def aggregate(views: dict) -> dict:
    """Means over views (iterations, probes, frame time, IoU, mean errors) and maxima (max, p99)."""
    out = {}
    trace_keys = [k for k in next(iter(views.values())) if k.startswith("trace")]
    for key in trace_keys:
        per = [v[key] for v in views.values()]
        out[key] = {
            "mean_iterations": _mean(p["mean_iterations"] for p in per),
            "p99_iterations": _max(p["p99_iterations"] for p in per),
            "max_iterations": _max(p["max_iterations"] for p in per),
            "capped_pixels": int(sum(p["capped_pixels"] for p in per)),
            "traced_pixels": int(sum(p["traced_pixels"] for p in per)),
            "probes_per_query": _mean(p["probes_per_query"] for p in per),
            "frame_seconds": _mean(p["frame_seconds"] for p in per),
        }
    image = {
        "silhouette_iou": _mean(v["silhouette_iou"] for v in views.values()),
        "silhouette_iou_min": min(v["silhouette_iou"] for v in views.values()),
        "depth_error_mean": _mean(v["depth_error"]["mean"] for v in views.values()),
        "depth_error_p99": _max(v["depth_error"]["p99"] for v in views.values()),
        "depth_error_max": _max(v["depth_error"]["max"] for v in views.values()),
    }
    names = {n for v in views.values() for n in v["normal_deg"]}
    for name in sorted(names):
        for ref in ("face", "vertex"):
            per = [v["normal_deg"][name][ref] for v in views.values() if name in v["normal_deg"]]
            image[f"normal_{name}_{ref}_mean_deg"] = _mean(p["mean"] for p in per)
            image[f"normal_{name}_{ref}_p99_deg"] = _max(p["p99"] for p in per)
    return {**out, "image": image}


def gl_description() -> dict:
    """Renderer/version/vendor of the GL context the numbers came from."""
    from adf_addon.gl.context import describe

    return describe()
