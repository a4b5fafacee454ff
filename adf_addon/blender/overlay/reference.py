"""Blender's own Workbench render of the scene: the reference the overlay's pictures are checked against.

Transparent film and no anti-aliasing, so the alpha channel is the exact
silhouette of what the camera sees; the picture goes through a PNG file
(a render result's pixels are not readable from Python) and comes back as
an array. Nothing here draws with ``gpu``.
"""

from __future__ import annotations

import numpy as np


def workbench_render(scene, camera_obj, size, path) -> np.ndarray:
    """Render ``scene`` through ``camera_obj`` at ``size`` = (width, height) to PNG ``path``.

    Returns:
        (H, W, 4) float32 RGBA in [0, 1], row 0 = top.
    """
    import bpy

    render = scene.render
    scene.camera = camera_obj
    render.engine = "BLENDER_WORKBENCH"
    render.resolution_x, render.resolution_y = (int(v) for v in size)
    render.resolution_percentage = 100
    render.film_transparent = True
    render.image_settings.file_format = "PNG"
    render.image_settings.color_mode = "RGBA"
    scene.display.render_aa = "OFF"
    render.filepath = str(path)
    bpy.ops.render.render(write_still=True)
    return read_png(path)


def read_png(path) -> np.ndarray:
    """(H, W, 4) float32 RGBA of an image file read by Blender, row 0 = top."""
    import bpy

    image = bpy.data.images.load(str(path), check_existing=False)
    try:
        w, h = image.size
        pixels = np.empty(w * h * 4, dtype=np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    return pixels.reshape(h, w, 4)[::-1].copy()


def silhouette(rgba: np.ndarray) -> np.ndarray:
    """(H, W) bool: pixels whose alpha is at least one half."""
    return rgba[..., 3] >= 0.5


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two boolean masks (1.0 when both are empty)."""
    union = np.count_nonzero(a | b)
    return 1.0 if union == 0 else np.count_nonzero(a & b) / union
