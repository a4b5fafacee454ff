"""The sheet test meshes and their cameras (shared by the study and tests/test_sheets.py).

Every sheet is off the lattice: the tilted disc is the top cap of a cylinder
(z = 0.5 before the tilt, not the domain's centre plane), the plates are
tilted about two axes and shifted, the mixed sheet is tilted.
"""

from __future__ import annotations

import math

import numpy as np

from adf_addon.core.mesh import Mesh
from adf_addon.shading import camera as cam

SIZE = (384, 384)
#: Elevations of the two disc views above the sheet's plane, degrees.
OBLIQUE_DEG, GRAZING_DEG = 35.0, 3.0


def tilted_disc() -> Mesh:
    """The issue's disc: the top cap of ``cylinder(radius=1, height=1, sections=64)`` tilted 0.5 rad about x."""
    import trimesh

    cyl = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=64)
    top = cyl.faces[np.all(cyl.vertices[cyl.faces][:, :, 2] > 0.49, axis=1)]
    tm = trimesh.Trimesh(cyl.vertices, top, process=True)
    tm.apply_transform(trimesh.transformations.rotation_matrix(0.5, [1, 0, 0]))
    return Mesh.from_arrays(tm.vertices, tm.faces)


def box_plate(tilted: bool = True) -> Mesh:
    """A closed 1 x 1 x 0.002 box, thinner than a level-8 cell; tilted (23°, -17°) and shifted off the lattice."""
    import trimesh

    tm = trimesh.creation.box(extents=(1.0, 1.0, 0.002))
    if tilted:
        tm.apply_transform(trimesh.transformations.euler_matrix(math.radians(23.0), math.radians(-17.0), 0.0))
        tm.apply_translation((0.0123, -0.0071, 0.0037))
    return Mesh.from_arrays(tm.vertices, tm.faces)


def sphere_with_sheet() -> Mesh:
    """A closed icosphere (r 0.5) with an open 1 x 1 square sheet (8 x 8 quads) attached, tilted, reaching into it."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.5)
    n = 8
    u, v = np.meshgrid(np.linspace(0.0, 1.0, n + 1), np.linspace(-0.5, 0.5, n + 1), indexing="ij")
    grid = np.stack([0.35 + u.ravel(), v.ravel(), np.zeros(u.size)], axis=1)
    rot = trimesh.transformations.euler_matrix(0.3, 0.2, 0.1)[:3, :3]
    grid = grid @ rot.T + (0.0, 0.013, 0.021)
    idx = np.arange(u.size).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    quads = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]) + len(sphere.vertices)
    vertices = np.concatenate([sphere.vertices, grid])
    faces = np.concatenate([sphere.faces, quads])
    return Mesh.from_arrays(vertices, faces)


def rotated_plane() -> Mesh:
    """Blender's *Plane* primitive (2 x 2, two triangles) with rotation (0.4, 0.2, 0) applied to the mesh."""
    import trimesh

    v = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [-1.0, 1.0, 0.0], [1.0, 1.0, 0.0]])
    rot = trimesh.transformations.euler_matrix(0.4, 0.2, 0.0, "sxyz")[:3, :3]  # Blender's XYZ Euler
    return Mesh.from_arrays(v @ rot.T, np.array([[0, 1, 3], [0, 3, 2]]))


def sheet_faces_of_mixed(mesh: Mesh) -> np.ndarray:
    """(F,) bool: the sheet's triangles in :func:`sphere_with_sheet` (those after the sphere's)."""
    import trimesh

    n_sphere = len(trimesh.creation.icosphere(subdivisions=4, radius=0.5).faces)
    out = np.zeros(len(mesh.faces), dtype=bool)
    out[n_sphere:] = True
    return out


def plane_frame(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(centre, normal, tangent)`` of a flat mesh: its vertices' mean, its largest triangle's unit normal and a
    unit vector in its plane."""
    v = mesh.vertices[np.unique(mesh.faces)]
    centre = v.mean(axis=0)
    largest = int(np.argmax(mesh.face_areas))
    a, b, c = (mesh.vertices[mesh.faces[largest, k]] for k in range(3))
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n)
    t = np.cross(n, [1.0, 0.0, 0.0])
    if np.linalg.norm(t) < 1e-6:
        t = np.cross(n, [0.0, 1.0, 0.0])
    return centre, n, t / np.linalg.norm(t)


def plane_camera(mesh: Mesh, elevation_deg: float, distance: float = 4.0) -> cam.Camera:
    """A perspective camera looking at a flat mesh's centre from ``elevation_deg`` above its plane."""
    centre, n, t = plane_frame(mesh)
    e = math.radians(elevation_deg)
    eye = centre + distance * (math.cos(e) * t + math.sin(e) * n)
    return cam.Camera(cam.look_at(eye, centre, n), cam.perspective(35.0, 1.0, 0.5, 10.0))


def iso_camera(mesh: Mesh) -> cam.Camera:
    """The ``iso`` view framing the mesh's bounds."""
    lo, hi = mesh.bounds
    return cam.frame_bounds(lo, hi, "iso")


def traced_and_raster(adf, mesh: Mesh, camera, max_iter: int = 64, size=SIZE):
    """``(traced image, mesh raster)`` of ``adf`` and ``mesh`` from the same camera (moderngl)."""
    from adf_addon.gl.mesh_raster import MeshRasterizer
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.shading.trace_settings import TraceSettings

    tracer = TraceRenderer(adf)
    raster = MeshRasterizer(mesh.vertices, mesh.faces, adf.origin, adf.size)
    try:
        return tracer.render(camera, size, TraceSettings(max_iter=max_iter)), raster.render(camera, size)
    finally:
        tracer.release()
        raster.release()


def silhouette(adf, mesh: Mesh, camera, max_iter: int = 64, size=SIZE) -> dict:
    """Silhouette IoU of the traced ADF against the rasterised mesh, same camera (moderngl)."""
    from adf_addon.gl.metrics import iou, trace_metrics

    img, ref = traced_and_raster(adf, mesh, camera, max_iter, size)
    m = trace_metrics(img.stats)
    return {"iou": iou(img.hit_mask, ref.mask), "mesh_pixels": int(ref.mask.sum()),
            "adf_pixels": int(img.hit_mask.sum()), "capped_pixels": m["capped_pixels"], "max_iter": max_iter}
