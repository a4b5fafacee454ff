"""The overlay drawn into a ``GPUOffScreen`` from a camera object: pictures and checks without a window.

The same :func:`.draw.draw_objects` the 3D view calls, with a camera's
matrices instead of a region's, so the tests and the demo see exactly what
the viewport would. :func:`draw_meshes` rasterises the meshes themselves
first when a picture (or a depth test) needs them: with the project's
``mesh`` program (the tracer's headlight Phong, so mesh and ADF compare
directly) or in one flat colour. In background mode the GPU must have been
initialised first (:func:`adf_addon.shading.blender_info.init_gpu_background`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import evaluated_triangles
from . import programs, transform
from .draw import draw_objects
from .trace_draw import column_major


@dataclass
class Frame:
    """One offscreen picture: ``color`` (H, W, 4) float32 and ``depth`` (H, W) float32 in [0, 1], row 0 = top."""

    color: np.ndarray
    depth: np.ndarray

    @property
    def drawn(self) -> np.ndarray:
        """(H, W) bool: pixels something was drawn to (depth below the cleared 1.0)."""
        return self.depth < 1.0


def camera_matrices(camera_obj, depsgraph, size) -> tuple[np.ndarray, np.ndarray]:
    """``(view, projection)`` (4, 4) float64 of a camera object for a ``size`` = (width, height) picture."""
    w, h = size
    view = transform.as_matrix(camera_obj.matrix_world.inverted())
    projection = transform.as_matrix(camera_obj.calc_matrix_camera(depsgraph, x=int(w), y=int(h)))
    return view, projection


def world_triangles(obj, depsgraph) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (V, 3) float64 world space, triangles (T, 3) int32)`` of a mesh object as evaluated."""
    vertices, triangles = evaluated_triangles(obj, depsgraph)
    world = transform.as_matrix(obj.matrix_world)
    return vertices.astype(np.float64) @ world[:3, :3].T + world[:3, 3], triangles


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """(V, 3) float32 area-weighted vertex normals (the ``mesh`` program's input)."""
    v = vertices[triangles]
    face = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    normals = np.zeros_like(vertices)
    for k in range(3):
        np.add.at(normals, triangles[:, k], face)
    return normals.astype(np.float32)


def draw_meshes(objects, depsgraph, view, projection, color=None) -> None:
    """Rasterise mesh ``objects`` (depth-tested, writing depth) into the bound framebuffer.

    ``color`` None: shaded by the ``mesh`` program; an RGBA tuple: flat, with
    Blender's ``UNIFORM_COLOR`` shader (easy to tell from the ADF in a test).
    """
    import gpu
    from gpu_extras.batch import batch_for_shader

    to_clip = transform.as_matrix(projection) @ transform.as_matrix(view)
    eye = np.linalg.inv(transform.as_matrix(view))[:3, 3]
    perspective = not np.allclose(transform.as_matrix(projection)[3], (0, 0, 0, 1))
    gpu.state.depth_test_set("LESS_EQUAL")
    gpu.state.depth_mask_set(True)
    for obj in objects:
        if obj.type != "MESH":
            continue
        vertices, triangles = world_triangles(obj, depsgraph)
        pos = vertices.astype(np.float32)
        if color is None:
            iface, shader = programs.program("mesh")
            batch = batch_for_shader(shader, "TRIS", {"pos": pos, "normal": vertex_normals(vertices, triangles)},
                                     indices=triangles)
            shader.bind()
            shader.uniform_float("u_to_clip", column_major(to_clip))
            direction = eye if perspective else np.linalg.inv(transform.as_matrix(view))[:3, 2]
            shader.uniform_float("eye", (*direction, 1.0 if perspective else 0.0))
        else:
            shader = gpu.shader.from_builtin("UNIFORM_COLOR")
            batch = batch_for_shader(shader, "TRIS", {"pos": pos}, indices=triangles)
            shader.bind()
            shader.uniform_float("color", color)
        with gpu.matrix.push_pop(), gpu.matrix.push_pop_projection():
            # UNIFORM_COLOR reads Blender's matrix stack; the mesh program ignores it.
            gpu.matrix.load_matrix(_mathutils(view))
            gpu.matrix.load_projection_matrix(_mathutils(projection))
            batch.draw(shader)


def _mathutils(m):
    from mathutils import Matrix

    return Matrix(transform.as_matrix(m).tolist())


def render(size, steps, clear=(0.0, 0.0, 0.0, 0.0)) -> Frame:
    """Run the drawing callables ``steps`` (in order) into a fresh RGBA32F offscreen of ``size``; read it back."""
    import gpu

    w, h = (int(v) for v in size)
    offscreen = gpu.types.GPUOffScreen(w, h, format="RGBA32F")
    try:
        with offscreen.bind():
            fb = gpu.state.active_framebuffer_get()
            fb.clear(color=clear, depth=1.0)
            for step in steps:
                step()
            # Flat buffers read back through the buffer protocol: to_list() would take ~0.3 s at 512².
            color_buf = gpu.types.Buffer("FLOAT", w * h * 4)
            depth_buf = gpu.types.Buffer("FLOAT", w * h)
            fb.read_color(0, 0, w, h, 4, 0, "FLOAT", data=color_buf)
            fb.read_depth(0, 0, w, h, data=depth_buf)
            color = np.frombuffer(memoryview(color_buf), dtype=np.float32)
            depth = np.frombuffer(memoryview(depth_buf), dtype=np.float32)
        gpu.state.depth_test_set("NONE")
        gpu.state.depth_mask_set(False)
    finally:
        offscreen.free()
    return Frame(color.reshape(h, w, 4)[::-1].copy(), depth.reshape(h, w)[::-1].copy())


def overlay_step(objects, view, projection, size, prefs):
    """A :func:`render` step that draws the overlay of ``objects`` exactly as the 3D view's callback does."""
    w, h = (int(v) for v in size)
    return lambda: draw_objects(objects, view, projection, (0, 0, w, h), prefs)


def mesh_step(objects, depsgraph, view, projection, color=None):
    """A :func:`render` step that rasterises the meshes (see :func:`draw_meshes`)."""
    return lambda: draw_meshes(objects, depsgraph, view, projection, color)
