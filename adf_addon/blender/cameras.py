"""Blender's cameras as the planner's :class:`~adf_addon.planning.view.ViewCamera`: the scene camera, the viewport.

Read by *Build ADFs for View* (:mod:`.view_ops`) and by the status that
compares a view-built ADF with the current view (:mod:`.status`); its own
module so the status needs nothing of the operator.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ParameterError
from ..planning import view as view_plan


def camera_key(camera: view_plan.ViewCamera | None) -> str | None:
    """A short fingerprint of a view (matrices and size): "built for this very view" in the status."""
    if camera is None:
        return None
    import hashlib

    h = hashlib.sha256(np.round(camera.view, 9).tobytes() + np.round(camera.projection, 9).tobytes())
    h.update(f"{camera.width}x{camera.height}".encode())
    return h.hexdigest()[:16]


def as_matrix(m) -> np.ndarray:
    return np.array([list(row) for row in m], dtype=np.float64)


def scene_camera(scene, depsgraph) -> view_plan.ViewCamera:
    """The scene camera at the render resolution; ParameterError with a clear message when unusable."""
    cam = scene.camera
    if cam is None:
        raise ParameterError("the scene has no camera: set one (Scene Properties > Camera) or use From Viewport")
    if cam.type != "CAMERA":
        raise ParameterError(f"the scene camera '{cam.name}' is a {cam.type.lower()}, not a camera")
    if cam.data.type == "PANO":
        raise ParameterError(f"camera '{cam.name}' is panoramic: Build for View plans perspective and "
                             "orthographic cameras only")
    r = scene.render
    w = max(1, int(r.resolution_x * r.resolution_percentage / 100))
    h = max(1, int(r.resolution_y * r.resolution_percentage / 100))
    world = as_matrix(cam.matrix_world)
    if abs(np.linalg.det(world[:3, :3])) < 1e-12:
        raise ParameterError(f"camera '{cam.name}' has a zero scale")
    rigid = world.copy()
    rigid[:3, :3] /= np.linalg.norm(rigid[:3, :3], axis=0)
    projection = as_matrix(cam.calc_matrix_camera(depsgraph, x=w, y=h, scale_x=r.pixel_aspect_x,
                                                  scale_y=r.pixel_aspect_y))
    return view_plan.ViewCamera(np.linalg.inv(rigid), projection, w, h)


def viewport_camera(context) -> view_plan.ViewCamera:
    """The 3D viewport's view at its region size."""
    space = getattr(context, "space_data", None)
    rv3d = getattr(space, "region_3d", None) if getattr(space, "type", None) == "VIEW_3D" else None
    area = getattr(context, "area", None)
    region = next((r for r in getattr(area, "regions", ()) if r.type == "WINDOW"), None)
    if rv3d is None or region is None:
        raise ParameterError("From Viewport needs a 3D viewport: run it from the 3D view's sidebar or menu")
    return view_plan.ViewCamera(as_matrix(rv3d.view_matrix), as_matrix(rv3d.window_matrix),
                                max(1, region.width), max(1, region.height))
