"""Scene and picture helpers of the overlay cases (import only inside a case: it imports bpy).

Every picture is drawn by the add-on's real draw function
(:func:`adf_addon.blender.overlay.draw.draw_objects`) into an offscreen,
after the one tiny Workbench render that makes ``gpu`` usable in
background mode.
"""

from __future__ import annotations

import bpy
import numpy as np
from bpy_helpers import add_monkey, fresh_scene
from mathutils import Vector

from adf_addon.blender.overlay import reference, snapshot
from adf_addon.blender.prefs import get_prefs
from adf_addon.shading.blender_info import init_gpu_background

#: Flat colour of rasterised meshes in the depth tests (the ADF is never pure red with alpha 1
#: except where the iterations view marks capped rays, which these tests do not use).
MESH_RED = (1.0, 0.0, 0.0, 1.0)


def start_with_monkey(level: int, **build_kwargs):
    """GPU initialised, empty scene, add-on registered, Suzanne built at ``level``; returns the object."""
    init_gpu_background()  # needs the factory scene's camera, so before the empty scene
    fresh_scene()
    obj = add_monkey()
    assert bpy.ops.object.adf_build(max_level=level, **build_kwargs) == {"FINISHED"}
    return obj


def add_camera(location, target=(0.0, 0.0, 0.0), lens: float = 50.0):
    """A camera object at ``location`` looking at ``target``."""
    data = bpy.data.cameras.new("overlay-camera")
    data.lens = lens
    data.clip_start, data.clip_end = 0.1, 100.0
    cam = bpy.data.objects.new("overlay-camera", data)
    bpy.context.scene.collection.objects.link(cam)
    aim(cam, location, target)
    return cam


def aim(cam, location, target=(0.0, 0.0, 0.0)) -> None:
    cam.location = location
    cam.rotation_euler = (Vector(target) - Vector(location)).to_track_quat("-Z", "Y").to_euler()
    bpy.context.view_layer.update()


def matrices(cam, size):
    return snapshot.camera_matrices(cam, bpy.context.evaluated_depsgraph_get(), size)


def overlay(objects, cam, size, meshes=None, mesh_color=MESH_RED) -> snapshot.Frame:
    """The overlay of ``objects`` from ``cam``, over the rasterised ``meshes`` (depth-tested) if given."""
    view, projection = matrices(cam, size)
    steps = []
    if meshes:
        steps.append(snapshot.mesh_step(meshes, bpy.context.evaluated_depsgraph_get(), view, projection, mesh_color))
    steps.append(snapshot.overlay_step(objects, view, projection, size, get_prefs()))
    return snapshot.render(size, steps)


def meshes_only(meshes, cam, size, color=MESH_RED) -> snapshot.Frame:
    view, projection = matrices(cam, size)
    return snapshot.render(size, [snapshot.mesh_step(meshes, bpy.context.evaluated_depsgraph_get(), view,
                                                     projection, color)])


def workbench_mask(cam, size, path) -> np.ndarray:
    """Silhouette of Blender's Workbench render of the scene through ``cam``."""
    return reference.silhouette(reference.workbench_render(bpy.context.scene, cam, size, path))


def hide_from_render(*objects) -> None:
    for obj in objects:
        obj.hide_render = True


def is_red(frame: snapshot.Frame) -> np.ndarray:
    c = frame.color
    return (c[..., 0] > 0.99) & (c[..., 1] < 0.01) & (c[..., 2] < 0.01)


def view_depth(depth: np.ndarray, projection: np.ndarray) -> np.ndarray:
    """Window depths [0, 1] of a perspective projection as view-space distances along -z."""
    ndc = 2.0 * depth.astype(np.float64) - 1.0
    return projection[2, 3] / (ndc + projection[2, 2])


def save_png(path, color: np.ndarray) -> None:
    """Write an offscreen colour (float RGBA, row 0 = top) for a look after a failure."""
    from adf_addon.shading.png import write_png

    write_png(str(path), (np.clip(color, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8))
