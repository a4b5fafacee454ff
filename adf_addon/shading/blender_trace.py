"""Trace an ADF with Blender's ``gpu`` module from the recipe: a check, and a reference for the viewport glue.

Everything a Blender draw handler needs, in order: compile the recipe, upload
the pack's textures (``RGBA32F`` / ``RG32F``), fill the ``TraceParams`` UBO
(std140 bytes from :mod:`.ubo`), set push constants, choose the box proxy
(:func:`camera.proxy_mode`) and draw. Imports ``gpu`` lazily; run it inside
Blender (or ``import bpy`` after :func:`blender_info.init_gpu_background`).

``python -m adf_addon.shading.blender_trace ADF.npz W H OUT.npy`` writes the
(H, W, 4) float32 colour of an iso view (row 0 = top) for comparison with
the moderngl renderer.
"""

from __future__ import annotations

import numpy as np

from . import camera as cam
from .blender_info import create_shader
from .interface import load_program, with_defines
from .query_paths import query_defines
from .trace_settings import TraceSettings, trace_block
from .ubo import pack_block

#: Texture formats by channel count (Blender uploads FLOAT buffers only).
_FORMATS = {1: "R32F", 2: "RG32F", 4: "RGBA32F"}
_CUBE = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=np.float32)
_CUBE_TRIS = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
              (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]


def gpu_texture(array: np.ndarray):
    """A ``gpu.types.GPUTexture`` of a pack array, (H, W, C) or (D, H, W, C); the brick layout's uint16 samples
    become unorm16 textures (a float upload of their codes drew nothing)."""
    import gpu

    from ..gpu.texture_layout import UNORM16_FORMATS, unorm16_upload_values

    array = np.asarray(array)
    if array.dtype == np.uint16:  # the brick layout's 16-bit samples: unorm16, uploaded as floats
        a, fmt = np.ascontiguousarray(unorm16_upload_values(array)), UNORM16_FORMATS[array.shape[-1]]
    else:
        a, fmt = np.ascontiguousarray(array, dtype=np.float32), _FORMATS[array.shape[-1]]
    size = (a.shape[1], a.shape[0]) if a.ndim == 3 else (a.shape[2], a.shape[1], a.shape[0])
    buf = gpu.types.Buffer("FLOAT", a.size, a.ravel())
    return gpu.types.GPUTexture(size, format=fmt, data=buf)


def trace_offscreen(adf, camera: cam.Camera, size, settings: TraceSettings | None = None, pack=None) -> np.ndarray:
    """(H, W, 4) float32 colour of one traced frame drawn by Blender, row 0 = top."""
    import gpu
    from gpu_extras.batch import batch_for_shader

    from ..gpu import pack as make_pack

    settings = settings or TraceSettings()
    w, h = size
    pack = pack or make_pack(adf, normals=settings.normals == "smooth")
    iface = with_defines(load_program("trace"), query_defines(pack.uniforms))  # the pack's query paths only
    shader = create_shader(iface)
    textures = {name: gpu_texture(a) for name, a in pack.textures.items()}
    block = iface.block("params")
    members = trace_block(settings, camera, adf, (0, 0, w, h), bounds=getattr(pack, "trace_bounds", None))
    ubo = gpu.types.GPUUniformBuf(pack_block(block, members))

    proxy = cam.proxy_mode(camera, adf.origin, adf.size)
    if proxy == "screen":
        quad = cam.screen_quad_u(camera, adf.origin, adf.size)
        batch = batch_for_shader(shader, "TRI_STRIP", {"pos": quad.tolist()})
    else:
        batch = batch_for_shader(shader, "TRIS", {"pos": _CUBE.tolist()}, indices=_CUBE_TRIS)

    offscreen = gpu.types.GPUOffScreen(w, h, format="RGBA32F")
    with offscreen.bind():
        fb = gpu.state.active_framebuffer_get()
        fb.clear(color=(0.0, 0.0, 0.0, 0.0), depth=1.0)
        gpu.state.depth_test_set("LESS_EQUAL")
        gpu.state.depth_mask_set(True)
        gpu.state.face_culling_set("NONE" if proxy == "screen" else ("BACK" if proxy == "front" else "FRONT"))
        u2c = cam.u_to_clip(camera, adf.origin, adf.size)
        gpu.state.front_facing_set(bool(np.linalg.det(u2c) > 0))  # True: clockwise front faces (mirroring camera)
        shader.bind()
        for name, value in {**pack.uniforms, "adf_size": adf.size}.items():
            kind = iface.uniform(name).type
            try:
                (shader.uniform_int if kind.is_integer else shader.uniform_float)(name, value)
            except ValueError:
                pass  # a path this pack's program does not compile (the hash's uniforms for a brick pack, the
                # sheet uniforms of an ADF without sheet leaves: docs/gpu-layout.md)
        for name, tex in textures.items():
            shader.uniform_sampler(name, tex)
        shader.uniform_block("params", ubo)
        batch.draw(shader)
        pixels = np.array(fb.read_color(0, 0, w, h, 4, 0, "FLOAT").to_list(), dtype=np.float32)
        gpu.state.face_culling_set("NONE")
        gpu.state.depth_test_set("NONE")
    offscreen.free()
    return pixels.reshape(h, w, 4)[::-1]


if __name__ == "__main__":
    import sys

    from ..core import storage
    from .blender_info import init_gpu_background

    init_gpu_background()
    path, width, height, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    adf = storage.load(path)
    frame = cam.frame_box(adf.origin, adf.size, "iso", aspect=width / height)
    np.save(out, trace_offscreen(adf, frame, (width, height)))
