"""An object's operation stack drawn live in the viewport: the stack tracer (``shaders/stack_trace``).

Per object with enabled steps, :func:`draw_stack` resolves the steps (:mod:`.resolve`: left-out steps are named
in the panel, the rest draws), and keeps one :class:`StackEntry` — the operands' packs in shared textures
(:func:`adf_addon.gpu.stack_pack.stack_pack`) and the program compiled for the stack's shape — until an operand's
ADF, the set of operands or the shape changes. Everything else (matrices, blend radii, distances, thicknesses,
t) is read at every draw into the uniform blocks, so moving an operand or scrubbing t redraws at once, with no
upload and no compile. A draw never raises: problems go to :func:`report` for the panel.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ...core.errors import ADFError
from ...gpu.stack_pack import stack_pack
from ...shading.stack_params import stack_frame
from ...shading.stack_program import STACK_PROGRAM, stack_interface, stack_shape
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
#: shape key -> (interface, GPUShader).
_PROGRAMS: dict = {}


def clear() -> None:
    """Drop every stack's textures and programs (unregister, file load)."""
    for cache in (_ENTRIES, _ADFS, _PROBLEMS, _PROGRAMS):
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
    """``(interface, GPUShader)`` of the stack tracer for a shape, compiled once per shape."""
    compiled = _PROGRAMS.get(iface_shape.key)
    if compiled is None:
        from ...shading.blender_info import create_shader
        from ...shading.interface import load_program

        iface = stack_interface(load_program(STACK_PROGRAM, programs.search_path()), iface_shape,
                                programs.search_path())
        compiled = _PROGRAMS[iface_shape.key] = (iface, create_shader(iface))
    return compiled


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


def _draw(entry: StackEntry, frame, camera, depth_camera, viewport, settings) -> None:
    import gpu

    iface, shader = entry.program
    batch, proxy = proxy_batch(shader, depth_camera, frame)
    params = frame.trace_block(settings, camera, viewport, depth_camera=depth_camera)
    ubo = gpu.types.GPUUniformBuf(pack_block(iface.block("params"), params))
    stack_ubo = gpu.types.GPUUniformBuf(pack_block(iface.block("stack"), frame.stack_block))
    gpu.state.face_culling_set("NONE" if proxy == "screen" else ("BACK" if proxy == "front" else "FRONT"))
    gpu.state.front_facing_set(bool(np.linalg.det(params["u_to_clip"]) > 0))
    try:
        shader.bind()
        for name, texture in entry.textures.items():
            shader.uniform_sampler(name, texture)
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
