"""An object's operation stack drawn live in the viewport: the stack tracer (``shaders/stack_trace``).

Per object with enabled steps, :func:`draw_stack` resolves the steps (:mod:`.resolve`: left-out steps are named
in the panel, the rest draws), and keeps one :class:`StackEntry` — the operands' packs in shared textures
(:func:`adf_addon.gpu.stack_pack.stack_pack`) and the program compiled for the stack's shape — until an operand's
ADF, the set of operands or the shape changes. Everything else (matrices, blend radii, distances, thicknesses,
t) is read at every draw into the uniform blocks, so moving an operand or scrubbing t redraws at once, with no
upload and no compile. A draw never raises: problems go to :func:`report` for the panel.

Each draw is two: the cone pass (``shaders/stack_cone``) into a float target of one texel per block of
:data:`~adf_addon.shading.stack_program.CONE_BLOCK` pixels a side (a texture kept per viewport size), then the
tracer, whose rays start where their block's cone found them clear of the surface (the same picture, fewer trips).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ...core.errors import ADFError
from ...gpu.stack_pack import stack_pack
from ...shading import camera as cam
from ...shading.stack_params import stack_frame
from ...shading.stack_program import (
    CONE_PROGRAM,
    STACK_PROGRAM,
    cone_target_size,
    stack_interface,
    stack_shape,
    uses_cone,
)
from ...shading.ubo import pack_block
from ..overlay import programs
from ..overlay.cache import mesh_key
from ..overlay.trace_draw import proxy_batch
from ..overlay.upload import gpu_texture
from .resolve import resolve, stored_pack

#: The 3D-texture side every GPU Blender runs on offers (OpenGL 4.3 and Vulkan drivers: 2048 and more).
MAX_3D_SIDE = 2048


@dataclass
class StackEntry:
    """One object's stack on the GPU: shared textures and the program for its shape."""

    key: tuple
    textures: dict
    shared: object
    packs: list
    program: tuple
    bytes: int


#: object session uid -> StackEntry.
_ENTRIES: dict = {}
#: mesh key -> its stored ADF (so each draw's operands share the ADF objects, and what they find once, such as
#: ``ADF.surface_box``).
_ADFS: dict = {}
#: object session uid -> the messages the panel shows.
_PROBLEMS: dict = {}
#: shape key -> ((interface, GPUShader) of the tracer, (interface, GPUShader) of its cone pass).
_PROGRAMS: dict = {}
#: (width, height) in blocks -> the cone pass's texture (a few viewport sizes at most).
_STARTS: dict = {}
#: The 1 x 1 start of 0 (:func:`_no_start`), made once.
_NO_START: list = []


def clear() -> None:
    """Drop every stack's textures, programs and cone targets (unregister, file load)."""
    for cache in (_ENTRIES, _ADFS, _PROBLEMS, _PROGRAMS, _STARTS, _NO_START):
        cache.clear()


def problems(obj) -> list[str]:
    """Messages about ``obj``'s stack from its last draw (left-out steps, a refused draw)."""
    return list(_PROBLEMS.get(obj.session_uid, ()))


def _cached_adf(mesh):
    key = mesh_key(mesh)
    if key is None:
        return None
    hit = _ADFS.get(key)
    if hit is None:
        from .. import store

        if len(_ADFS) > 64:
            _ADFS.clear()
        hit = _ADFS[key] = store.load_adf(mesh)
    return hit


def stack_program(iface_shape):
    """``((interface, GPUShader) of the tracer, the same of its cone pass)`` for a shape, compiled once per shape."""
    compiled = _PROGRAMS.get(iface_shape.key)
    if compiled is None:
        from ...shading.blender_info import create_shader
        from ...shading.interface import load_program

        pair = []
        for name in (STACK_PROGRAM, CONE_PROGRAM) if uses_cone(iface_shape) else (STACK_PROGRAM,):
            iface = stack_interface(load_program(name, programs.search_path()), iface_shape, programs.search_path())
            pair.append((iface, create_shader(iface)))
        compiled = _PROGRAMS[iface_shape.key] = (pair[0], pair[1] if len(pair) > 1 else None)
    return compiled


def _no_start():
    """A 1 x 1 start of 0 for the tracer's start sampler where no cone pass runs (every ray from its box entry)."""
    import gpu

    if not _NO_START:
        _NO_START.append(gpu.types.GPUTexture((1, 1), format="RGBA32F", data=gpu.types.Buffer("FLOAT", 4, [0.0] * 4)))
    return _NO_START[0]


def _start_target(viewport):
    """``(size, texture, framebuffer)``: the cone pass's target for ``viewport`` (x, y, width, height), one texel
    per block. A framebuffer of its own, not a GPUOffScreen: leaving an offscreen's ``bind()`` does not bring back
    the offscreen the overlay itself may be drawing into (measured: the snapshot's frames came back empty). The
    texture is kept per size; the framebuffer is made for this draw, for a framebuffer belongs to the GPU context
    of the window it was made in, and each window draws in its own."""
    import gpu

    size = cone_target_size(viewport)
    texture = _STARTS.get(size)
    if texture is None:
        if len(_STARTS) >= 4:  # windows resized: start again
            _STARTS.clear()
        texture = _STARTS[size] = gpu.types.GPUTexture(size, format="RGBA32F")
    return size, texture, gpu.types.GPUFrameBuffer(color_slots=(texture,))


def _entry(obj, resolved, keys: tuple, budget_bytes: float) -> StackEntry | None:
    """The object's entry for ``resolved`` (its operands' meshes' keys: ``keys``), made anew when they or the
    stack's shape changed."""
    entry = _ENTRIES.get(obj.session_uid)
    packs = entry.packs if entry is not None and entry.key[0] == keys else [
        stored_pack(m, o.adf) for m, o in zip(resolved.meshes, resolved.stack.operands, strict=True)]
    shape = stack_shape(resolved.stack, [p.uniforms for p in packs])
    if entry is not None and entry.key == (keys, shape.key):
        return entry
    import gpu

    limits = {"2d": int(gpu.capabilities.max_texture_size_get()), "3d": MAX_3D_SIDE}
    shared = stack_pack(packs, limits)
    if shared.bytes > budget_bytes:
        raise ADFError(f"the stack's textures need {shared.bytes / 2**20:.1f} MiB, more than the GPU memory "
                       f"budget of {budget_bytes / 2**20:.0f} MiB (Preferences)")
    entry = StackEntry((keys, shape.key), {name: gpu_texture(a) for name, a in shared.textures.items()}, shared,
                       packs, stack_program(shape), shared.bytes)
    _ENTRIES[obj.session_uid] = entry
    return entry


def draw_stack(obj, world, view, projection, viewport, budget_bytes: float, settings_of, placement) -> bool | None:
    """Draw ``obj``'s stack; None when it has no usable step (the caller draws the plain ADF), else whether drawn.

    ``settings_of(display, entry)`` and ``placement(obj, world, display, entry, view, projection)`` are the
    overlay's own (:mod:`..overlay.draw`), so the stack honours the display settings and modes as one ADF does.
    """
    if not getattr(getattr(obj, "adf_stack", None), "steps", None):
        return None
    resolved = resolve(obj, load=_cached_adf)
    _PROBLEMS[obj.session_uid] = [message for _number, message in resolved.problems]
    if resolved.stack is None:
        return None
    entry = _entry(obj, resolved, tuple(mesh_key(m) for m in resolved.meshes), budget_bytes)
    frame = stack_frame(resolved.stack, entry.shared, [p.trace_bounds for p in entry.packs])
    # What placement() and settings_of() read of an entry: the stack's cube and finest cell.
    shim = SimpleNamespace(origin=frame.origin, size=frame.size, finest_cell=frame.finest,
                           centre=frame.origin + 0.5 * frame.size)
    display = obj.adf_display
    camera, depth_camera = placement(obj, world, display, shim, view, projection)
    _draw(entry, frame, camera, depth_camera, viewport, settings_of(display, shim))
    return True


def _cone_pass(entry: StackEntry, frame, depth_camera, viewport, ubo, stack_ubo):
    """Draw the cone pass into its offscreen target; returns the target's texture (the starts)."""
    import gpu
    from gpu_extras.batch import batch_for_shader

    _iface, shader = entry.program[1]
    size, starts, target = _start_target(viewport)
    quad = batch_for_shader(shader, "TRI_STRIP", {"pos": cam.screen_quad_u(depth_camera, frame.origin, frame.size)})
    region = gpu.state.viewport_get()
    with target.bind():  # the framebuffer drawn into before comes back after
        target.clear(color=(0.0, 0.0, 0.0, 0.0))
        gpu.state.viewport_set(0, 0, size[0], size[1])
        gpu.state.depth_test_set("NONE")
        gpu.state.depth_mask_set(False)
        gpu.state.face_culling_set("NONE")
        shader.bind()
        for name, texture in entry.textures.items():
            shader.uniform_sampler(name, texture)
        shader.uniform_block("params", ubo)
        shader.uniform_block("stack", stack_ubo)
        quad.draw(shader)
    gpu.state.viewport_set(*region)
    return starts


def _draw(entry: StackEntry, frame, camera, depth_camera, viewport, settings) -> None:
    import gpu

    iface, shader = entry.program[0]
    batch, proxy = proxy_batch(shader, depth_camera, frame)
    params = frame.trace_block(settings, camera, viewport, depth_camera=depth_camera)
    ubo = gpu.types.GPUUniformBuf(pack_block(iface.block("params"), params))
    stack_ubo = gpu.types.GPUUniformBuf(pack_block(iface.block("stack"), frame.stack_block))
    depth_test = gpu.state.depth_test_get()
    depth_mask = gpu.state.depth_mask_get()
    starts = _cone_pass(entry, frame, depth_camera, viewport, ubo, stack_ubo) if entry.program[1] else _no_start()
    gpu.state.depth_test_set(depth_test)
    gpu.state.depth_mask_set(depth_mask)
    gpu.state.face_culling_set("NONE" if proxy == "screen" else ("BACK" if proxy == "front" else "FRONT"))
    gpu.state.front_facing_set(bool(np.linalg.det(params["u_to_clip"]) > 0))
    try:
        shader.bind()
        for name, texture in entry.textures.items():
            shader.uniform_sampler(name, texture)
        shader.uniform_sampler("stack_start", starts)
        shader.uniform_block("params", ubo)
        shader.uniform_block("stack", stack_ubo)
        batch.draw(shader)
    finally:
        gpu.state.face_culling_set("NONE")
        gpu.state.front_facing_set(False)


def sweep(live_uids) -> None:
    """Forget stacks of objects no longer drawn (``live_uids``: session uids of objects with steps)."""
    for uid in [u for u in _ENTRIES if u not in live_uids]:
        _ENTRIES.pop(uid, None)
        _PROBLEMS.pop(uid, None)
