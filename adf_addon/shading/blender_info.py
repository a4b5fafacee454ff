"""Blender ``GPUShaderCreateInfo`` equivalent of a program interface, as plain data.

:func:`recipe` turns a :class:`ProgramInterface` into a :class:`BlenderRecipe`:
an ordered list of ``(method, *args)`` calls on ``gpu.types.GPUShaderCreateInfo``
plus the ``GPUStageInterfaceInfo`` blocks they refer to, e.g.::

    ("define", "ADF_HOST_BLENDER", "1")
    ("typedef_source", "struct TraceParams {...};")
    ("push_constant", "FLOAT", "adf_size")
    ("sampler", 0, "FLOAT_2D", "adf_cells")
    ("uniform_buf", 0, "TraceParams", "params")
    ("vertex_in", 0, "VEC3", "pos")
    ("vertex_out", "trace_iface")              # names recipe.interfaces["trace_iface"]
    ("fragment_out", 0, "VEC4", "frag_color")
    ("depth_write", "ANY")
    ("vertex_source", "...")  ("fragment_source", "...")

Any bpy glue can replay it mechanically; :func:`apply_recipe` does exactly
that (importing ``gpu`` lazily, so this module stays importable without
Blender). Blender writes its own prelude (version, declarations, its
compatibility macros), so the sources here are the bare bodies, concatenated;
they must use only standard GLSL built-ins.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .interface import ProgramInterface


@dataclass(frozen=True)
class BlenderRecipe:
    """Data needed to build one Blender shader.

    Attributes:
        name: program name.
        calls: ``(method, *args)`` tuples for ``GPUShaderCreateInfo``, in order.
        interfaces: name → list of ``(qualifier_method, TYPE, member)`` for
            ``GPUStageInterfaceInfo`` (qualifier ``smooth`` | ``flat`` | ``no_perspective``).
        typedef_source: the UBO struct definitions (also inside ``calls``).
        push_constant_bytes: bytes of push constants (<= 128 once validated).
    """

    name: str
    calls: list = field(default_factory=list)
    interfaces: dict = field(default_factory=dict)
    typedef_source: str = ""
    push_constant_bytes: int = 0


def _body(iface: ProgramInterface, stage: str) -> str:
    parts = [f"/* --- {path.name} --- */\n{text}\n" for path, text in iface.sources(stage)]
    return "".join(parts)


def recipe(iface: ProgramInterface) -> BlenderRecipe:
    """The create-info calls that declare ``iface`` in Blender."""
    from .glsl_types import INTERPOLATIONS

    calls: list = [("define", "ADF_HOST_BLENDER", "1")]
    calls += [("define", name, str(value)) for name, value in iface.defines.items()]  # Blender takes strings
    typedefs = "".join(b.typedef_source() for b in iface.blocks)
    if typedefs:
        calls.append(("typedef_source", typedefs))
    calls += [("push_constant", u.type.blender, u.name) for u in iface.uniforms]
    calls += [("sampler", s.slot, s.type, s.name) for s in iface.samplers]
    calls += [("uniform_buf", b.slot, b.type_name, b.name) for b in iface.blocks]
    calls += [("vertex_in", a.location, a.type.blender, a.name) for a in iface.vertex_inputs]
    interfaces = {}
    if iface.varyings:
        iface_name = f"{iface.name}_iface"
        interfaces[iface_name] = [(INTERPOLATIONS[v.interpolation], v.type.blender, v.name) for v in iface.varyings]
        calls.append(("vertex_out", iface_name))
    calls += [("fragment_out", a.location, a.type.blender, a.name) for a in iface.fragment_outputs]
    if iface.depth_write != "unchanged":
        calls.append(("depth_write", iface.depth_write.upper()))
    calls.append(("vertex_source", _body(iface, "vertex")))
    calls.append(("fragment_source", _body(iface, "fragment")))
    return BlenderRecipe(iface.name, calls, interfaces, typedefs, iface.push_constant_bytes)


def apply_recipe(rec: BlenderRecipe):
    """Build a ``gpu.types.GPUShaderCreateInfo`` from ``rec`` (needs Blender's ``gpu`` module).

    Returns ``(info, interfaces)``; keep ``interfaces`` (the
    ``GPUStageInterfaceInfo`` objects) alive until the shader is created.
    """
    import gpu  # lazy: only inside Blender

    info = gpu.types.GPUShaderCreateInfo()
    interfaces = {}
    for name, members in rec.interfaces.items():
        stage_iface = gpu.types.GPUStageInterfaceInfo(name)
        for qualifier, type_name, member in members:
            getattr(stage_iface, qualifier)(type_name, member)
        interfaces[name] = stage_iface
    for method, *args in rec.calls:
        if method == "vertex_out":
            info.vertex_out(interfaces[args[0]])
        else:
            getattr(info, method)(*args)
    return info, interfaces


def create_shader(iface: ProgramInterface):
    """Compile ``iface`` with Blender: ``gpu.shader.create_from_info`` of its recipe."""
    import gpu  # lazy: only inside Blender

    info, _keep = apply_recipe(recipe(iface))
    return gpu.shader.create_from_info(info)


def init_gpu_background() -> None:
    """Make ``gpu`` usable in ``blender --background`` / ``import bpy``.

    Blender creates its GPU context lazily. 5.2 and later have ``gpu.init()``
    for exactly this (and refuse ``gpu`` calls until it ran); older ones only
    make the context when something renders, so there one 8x8 Workbench frame
    of the current scene is rendered (its render engine and resolution are
    changed: call it before setting a scene up).
    """
    import bpy  # lazy: only inside Blender (and first: ``gpu`` exists once bpy is imported)
    import gpu

    if hasattr(gpu, "init"):
        gpu.init()  # idempotent; raises SystemError when no backend can start
        return
    scene = bpy.context.scene
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x = scene.render.resolution_y = 8
    scene.render.resolution_percentage = 100
    bpy.ops.render.render()


def compile_all(search_path=None) -> dict:
    """Compile every program on the search path with Blender, and every query-path variant of those that
    include the query library (:func:`.query_paths.every_variant`); name → ``"ok"`` or the error text."""
    from .interface import list_programs, load_program, with_defines
    from .query_paths import every_variant
    from .stack_program import CONE_PROGRAM, STACK_PROGRAM, example_interfaces

    results = {}
    for name in list_programs(search_path):
        try:
            iface = load_program(name, search_path)
        except Exception as exc:  # report every program, not just the first failure
            results[name] = f"{type(exc).__name__}: {exc}"
            continue
        if name in (STACK_PROGRAM, CONE_PROGRAM):  # compiled only with the bodies a stack's shape generates
            variants = example_interfaces(iface, search_path)
        else:
            variants = [(name if d is None else f"{name}[{','.join(f'{k}={v}' for k, v in d.items())}]",
                         with_defines(iface, d))
                        for d in [None] + (every_variant() if "ADF_QUERY_PATHS" in iface.defines else [])]
        for label, variant in variants:
            try:
                create_shader(variant)
                results[label] = "ok"
            except Exception as exc:
                results[label] = f"{type(exc).__name__}: {exc}"
    return results


if __name__ == "__main__":
    # python -m adf_addon.shading.blender_info  -> JSON {program: "ok" | error} on the last stdout line
    import json
    import sys

    init_gpu_background()
    outcome = compile_all()
    print(json.dumps(outcome, sort_keys=True))
    sys.exit(0 if all(v == "ok" for v in outcome.values()) else 1)
