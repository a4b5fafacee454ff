"""Evaluated object-space triangles of mesh objects, read with ``foreach_get``.

The ADF is built from what the user sees: the mesh with its modifiers, as the
depsgraph evaluated it (edit-mode changes included), in the object's local
space so it follows the object's transform and linked duplicates can share it.
"""

from __future__ import annotations

import numpy as np


def evaluated_triangles(obj, depsgraph) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (V, 3) float32, triangles (T, 3) int32)`` of ``obj``'s evaluated mesh."""
    obj_eval = obj.evaluated_get(depsgraph)
    mesh = obj_eval.to_mesh()
    try:
        mesh.calc_loop_triangles()
        vertices = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.vertices.foreach_get("co", vertices)
        triangles = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
        mesh.loop_triangles.foreach_get("vertices", triangles)
    finally:
        obj_eval.to_mesh_clear()
    return vertices.reshape(-1, 3), triangles.reshape(-1, 3)


def updated_originals(depsgraph) -> list:
    """The original IDs (objects, meshes) whose evaluated geometry this depsgraph update changed."""
    return [update.id.original for update in depsgraph.updates if update.is_updated_geometry]
