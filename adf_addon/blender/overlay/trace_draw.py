"""One object's ADF sphere-traced with the ``trace`` program (after :mod:`adf_addon.shading.blender_trace`).

The draw is the shader engineer's reference draw with the viewport's state
instead of an offscreen of its own: the box proxy chosen by
:func:`adf_addon.shading.camera.proxy_mode` (front faces, back faces when the
near plane cuts the box, a screen quad when both planes do), the
``TraceParams`` block packed by :mod:`adf_addon.shading.ubo`, the pack's
uniforms as push constants. The caller sets depth test and depth writes;
the fragment shader writes ``gl_FragDepth`` of each hit, so the ADF and the
scene occlude each other.
"""

from __future__ import annotations

import numpy as np

from ...shading import camera as cam
from ...shading.trace_settings import TraceSettings, trace_block
from ...shading.ubo import pack_block

#: Unit cube of u space (corner = dx + 2 dy + 4 dz) and its 12 triangles, outward-facing counter-clockwise.
CUBE = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=np.float32)
CUBE_TRIS = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
             (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]


def column_major(m) -> list[float]:
    """A (4, 4) row-major matrix as the 16 floats ``uniform_float`` expects (column-major)."""
    return np.asarray(m, dtype=np.float64).T.reshape(-1).tolist()


def set_uniform(shader, iface, name: str, value) -> None:
    """Set one push constant by its declared type; a uniform the compiler removed is skipped."""
    kind = iface.uniform(name).type
    try:
        (shader.uniform_int if kind.is_integer else shader.uniform_float)(name, value)
    except ValueError:
        pass  # optimised out (docs/gpu-layout.md: "the host should tolerate a missing location")


def proxy_batch(shader, camera: cam.Camera, entry):
    """``(batch, proxy mode)``: the geometry that gives each covered pixel one fragment."""
    from gpu_extras.batch import batch_for_shader

    proxy = cam.proxy_mode(camera, entry.origin, entry.size)
    if proxy == "screen":
        quad = cam.screen_quad_u(camera, entry.origin, entry.size)
        return batch_for_shader(shader, "TRI_STRIP", {"pos": quad}), proxy
    return batch_for_shader(shader, "TRIS", {"pos": CUBE}, indices=CUBE_TRIS), proxy


def draw_trace(program, entry, camera: cam.Camera, viewport, settings: TraceSettings,
               depth_camera: cam.Camera | None = None) -> None:
    """Trace ``entry``'s ADF seen by ``camera`` (object-space, see :mod:`.transform`) into the bound framebuffer.

    Args:
        program: ``(interface, GPUShader)`` of ``trace``.
        entry: a :class:`.cache.Entry`.
        viewport: (x, y, width, height) of the framebuffer region, pixels.
        depth_camera: the same camera with a depth-biased projection (Over mode), or None.
            The shader takes its rays from ``params.clip_to_u`` and its depth from
            ``params.u_to_clip``, so the bias goes into ``u_to_clip`` (and the proxy) only:
            the rays stay exact (an unprojection through a biased inverse can
            land beyond infinity when the far plane is far).
    """
    import gpu

    iface, shader = program
    depth_camera = depth_camera or camera
    batch, proxy = proxy_batch(shader, depth_camera, entry)
    block = iface.block("params")
    members = trace_block(settings, camera, entry, viewport, depth_camera=depth_camera, bounds=entry.trace_bounds)
    ubo = gpu.types.GPUUniformBuf(pack_block(block, members))
    u2c = members["u_to_clip"]
    gpu.state.face_culling_set("NONE" if proxy == "screen" else ("BACK" if proxy == "front" else "FRONT"))
    # A mirroring matrix (negative scale, or a mirroring camera) reverses the cube's winding.
    gpu.state.front_facing_set(bool(np.linalg.det(u2c) > 0))
    try:
        shader.bind()
        for name, value in {**entry.uniforms, "adf_size": entry.size}.items():
            set_uniform(shader, iface, name, value)
        for name, texture in entry.textures.items():
            shader.uniform_sampler(name, texture)
        shader.uniform_block("params", ubo)
        batch.draw(shader)
    finally:
        gpu.state.face_culling_set("NONE")
        gpu.state.front_facing_set(False)
