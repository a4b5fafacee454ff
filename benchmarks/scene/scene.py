"""The benchmark's scene, and camera images of a set of ADFs (or meshes) placed at world matrices.

The headless renderer (``adf_addon.gl``) draws one ADF in its own
coordinates; an object at world matrix ``W`` is drawn with the camera's view
folded into it (``view @ W``, as the Blender overlay does), and the objects
are composited per pixel by their hit points' distance along the camera axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adf_addon.core.mesh import Mesh
from adf_addon.planning.view import SceneObject, ViewCamera

from ..render.benchmark import SHARED

DISTANCES = (3.0, 6.0, 12.0, 24.0, 48.0)
#: Where each Suzanne sits across the image (NDC x), so that none hides another.
SPREAD = (-0.55, -0.2, 0.1, 0.35, 0.55)
FOV_DEG = 40.0
SIZE = (960, 540)


def suzanne() -> Mesh:
    """``../shared/meshes/suzanne.obj`` centred on its bounding box, turned Z-up and facing -Y (read in place)."""
    import trimesh

    tm = trimesh.load(SHARED / "suzanne.obj", process=False, force="mesh")
    v = np.asarray(tm.vertices, dtype=np.float64)
    v = v - 0.5 * (v.min(axis=0) + v.max(axis=0))
    v = v @ np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # (x, y, z) -> (x, -z, y)
    return Mesh.from_arrays(v, np.asarray(tm.faces))


def camera(size=SIZE) -> ViewCamera:
    """At the origin looking down +Y, Z up, 40 degrees across the wider side."""
    return ViewCamera.perspective((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), fov_deg=FOV_DEG, width=size[0],
                                  height=size[1], near=0.1, far=200.0)


def world(position, scale: float) -> np.ndarray:
    w = np.eye(4)
    w[:3, :3] *= scale
    w[:3, 3] = position
    return w


def objects(mesh: Mesh, scale: float, size=SIZE, on_axis: bool = False) -> list:
    """The five Suzannes (each its own ADF key) near to far, one behind the camera, one outside the frustum."""
    tan_x = math.tan(math.radians(FOV_DEG) / 2.0)
    out = []
    for d, x in zip(DISTANCES, SPREAD, strict=True):
        offset = 0.0 if on_axis else x * d * tan_x
        out.append(SceneObject(f"suzanne-{d:g}", mesh, world((offset, d, 0.0), scale)))
    out.append(SceneObject("behind", mesh, world((0.0, -5.0, 0.0), scale)))
    out.append(SceneObject("outside", mesh, world((4.0 * 5.0 * tan_x, 5.0, 0.0), scale)))
    return out


@dataclass
class Image:
    """A composited camera image.

    Attributes:
        color: (H, W, 4) uint8.
        depth: (H, W) float64 distance along the view axis of the surface hit (inf: nothing).
        point: (H, W, 3) float64 world point hit (nan: nothing).
        owner: (H, W) int index of the object hit (-1: nothing).
    """

    color: np.ndarray
    depth: np.ndarray
    point: np.ndarray
    owner: np.ndarray

    @property
    def mask(self) -> np.ndarray:
        return self.owner >= 0


def _local_camera(cam: ViewCamera, w: np.ndarray):
    from adf_addon.shading.camera import Camera

    return Camera(cam.view @ w, cam.projection)


def _composite(layers, cam: ViewCamera, size) -> Image:
    """``layers``: (color (H, W, 4) uint8, world points (H, W, 3) with nan where not hit) per object."""
    w, h = size
    out = Image(np.zeros((h, w, 4), np.uint8), np.full((h, w), np.inf), np.full((h, w, 3), np.nan),
                np.full((h, w), -1, dtype=np.int64))
    for i, (color, pts) in enumerate(layers):
        hit = np.all(np.isfinite(pts), axis=2)
        z = np.full((h, w), np.inf)
        z[hit] = -cam.eye_space(pts[hit])[:, 2]
        front = hit & (z < out.depth)
        out.color[front], out.depth[front], out.point[front], out.owner[front] = color[front], z[front], pts[front], i
    return out


def _to_world(u: np.ndarray, origin, size: float, w: np.ndarray) -> np.ndarray:
    local = np.asarray(origin, dtype=np.float64) + u.astype(np.float64) * float(size)
    return local @ w[:3, :3].T + w[:3, 3]


def render_adfs(placed, cam: ViewCamera, size=SIZE) -> Image:
    """``placed``: [(ADF, GPU pack, world matrix)]: the traced scene."""
    from adf_addon.gl.renderer import TraceRenderer

    layers = []
    for adf, pack, w in placed:
        r = TraceRenderer(adf, pack=pack)
        try:
            img = r.render(_local_camera(cam, w), size)
        finally:
            r.release()
        pts = np.full(img.hit.shape[:2] + (3,), np.nan)
        hit = img.hit_mask
        pts[hit] = _to_world(img.hit[hit][:, :3], adf.origin, adf.size, w)
        layers.append((img.color, pts))
    return _composite(layers, cam, size)


def render_meshes(placed, cam: ViewCamera, size=SIZE) -> Image:
    """``placed``: [(Mesh, world matrix)]: the exact meshes, rasterised with the same camera."""
    from adf_addon.gl.mesh_raster import MeshRasterizer

    layers = []
    for mesh, w in placed:
        lo, hi = mesh.bounds
        r = MeshRasterizer(mesh.vertices, mesh.faces, lo, float((hi - lo).max()))
        try:
            img = r.render(_local_camera(cam, w), size)
        finally:
            r.release()
        pts = np.full(img.hit.shape[:2] + (3,), np.nan)
        pts[img.mask] = _to_world(img.hit[img.mask][:, :3], lo, float((hi - lo).max()), w)
        layers.append((img.color, pts))
    return _composite(layers, cam, size)


def compare(a: Image, b: Image, cam: ViewCamera) -> dict:
    """Silhouette IoU of two images, and their surface points' distance on screen where both hit.

    The depth error in pixels: the world distance between the two hit points
    of a pixel times the pixels per unit there (``ViewCamera.pixels_per_unit``,
    the planner's own measure), so it reads as "how far the surface moved, as
    seen on screen".
    """
    from adf_addon.gl.metrics import iou

    both = a.mask & b.mask
    d = np.linalg.norm(a.point[both] - b.point[both], axis=1) * cam.pixels_per_unit(a.point[both])
    same = a.owner[both] == b.owner[both]
    d = d[same]  # a pixel that sees another object in one image is a silhouette matter, counted by the IoU
    stats = {"pixels": int(len(d)), "mean": 0.0, "p99": 0.0, "max": 0.0}
    if len(d):
        stats.update(mean=float(d.mean()), p99=float(np.percentile(d, 99)), max=float(d.max()))
    return {"iou": iou(a.mask, b.mask), "depth_error_px": stats, "pixels_a": int(a.mask.sum()),
            "pixels_b": int(b.mask.sum())}
