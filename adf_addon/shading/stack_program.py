"""The stack tracer's program for one stack's shape: a copy of the query library per operand, and its steps.

``shaders/stack_trace.program.json`` declares what never changes: the shared samplers
(:data:`adf_addon.gpu.stack_pack.SHARED`), the ``TraceParams`` block of the single-ADF tracer and the
``StackParams`` block (per operand: its pack's uniforms, its texture bases, its matrix and box; per step: its
numbers). What depends on the stack is generated here and goes in before ``stack_trace.frag.glsl``:

- per operand ``i``, ``shaders/lib/adf_query.glsl`` with every ``adf_`` name spelled ``adf{i}_`` and every
  ``ADF_`` name ``ADF{i}_``, so N copies live in one program, each compiled for its own pack's paths (its
  ``ADF{i}_QUERY_PATHS``, ``ADF{i}_NORMAL_FORMATS``, ``ADF{i}_SHEETS``, as :mod:`.query_paths` gives them);
  its uniforms are macros reading the operand's ``StackParams`` rows, and each ``texelFetch`` of one of its
  textures reads the shared texture at the operand's base (:mod:`adf_addon.gpu.stack_pack`);
- ``stack_operand{i}(p)``: the operand's field at a stack-space point, or, where it is provably far (outside
  its box, or on a ray that misses the box, :func:`adf_addon.fields.stack.skip_margins`), a bound that costs
  no texture fetch;
- ``stack_field(p)``: the steps, unrolled, with the operations of ``stack_trace.frag.glsl``.

The shape (layouts, step operations, which operands are read) is compiled in; every number (matrices, blend
radii, distances, thicknesses, t) is a uniform, so moving an operand or scrubbing t redraws without a compile.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

from ..fields.stack import BOOLEANS, Stack, skip_margins
from .glsl_scan import strip_comments
from .interface import ProgramInterface, resolve, validate
from .query_paths import query_defines

#: ``ADF_QUERY_PATHS`` and friends of each operand, then the stack's steps: what a compiled program depends on.
#: Step codes: the GLSL operation of each step (``stack_trace.frag.glsl``'s ``stack_step_*``).
STEP_FUNCTIONS = {"union": "stack_union", "intersection": "stack_intersection", "difference": "stack_difference",
                  "offset": "stack_offset", "shell": "stack_shell", "morph": "stack_morph"}
#: Shell sides in ``stack_shell``'s ``side`` argument.
SHELL_SIDES = {"inward": 0, "outward": 1, "centred": 2}
#: The per-operand uniforms of the query library and the ``StackParams`` expressions that hold them.
UNIFORM_ROWS = {
    "adf_max_level": ("op_a", "x"), "adf_hash_size": ("op_a", "y"), "adf_hash_width": ("op_a", "z"),
    "adf_hash_max_probes": ("op_a", "w"), "adf_leaves_width": ("op_b", "x"), "adf_grid_level": ("op_b", "y"),
    "adf_normal_mode": ("op_b", "z"), "adf_normals_width": ("op_b", "w"), "adf_brick_level": ("op_c", "x"),
    "adf_brick_shifts": ("op_c", "y"), "adf_sheet_split": ("op_c", "z"), "adf_sheet_table": ("op_c", "w"),
    "adf_rim_base": ("op_d", "x"), "adf_coarse_count": ("op_d", "y"), "adf_coarse_ends_lo": ("op_ends_lo", ""),
    "adf_coarse_ends_hi": ("op_ends_hi", ""), "adf_size": ("op_f", "x"), "adf_sheet_half": ("op_f", "y"),
}
#: Each library texture: its shared sampler, its base's row and component, and its rank.
TEXTURES = {
    "adf_hash": ("op_rows", "x", 2), "adf_leaves": ("op_rows", "y", 2), "adf_normals": ("op_rows", "z", 2),
    "adf_brick_info": ("op_rows", "w", 2), "adf_coarse_info": ("op_bases", "x", 2),
    "adf_sheet_masks": ("op_bases", "y", 2), "adf_grid": ("op_bases", "z", 3), "adf_bricks": ("op_bases", "w", 3),
    "adf_brick_normals": ("op_planes", "x", 3),
}
#: The program's name (``shaders/stack_trace.program.json``).
STACK_PROGRAM = "stack_trace"
#: A cutter's stand-in far from its box: larger than any distance, so ``max(f, -g)`` is ``f`` there.
FAR = "1.0e30"


@dataclass(frozen=True)
class StackShape:
    """What a stack's program is compiled for.

    Attributes:
        defines: per operand, its pack's query defines (:func:`.query_paths.query_defines`).
        steps: per step, ``(operation, operand index or -1, shell side code)``.
        skips: per operand, whether it may be stood in for far from its box (:func:`.stack.skip_margins`).
        cutters: per operand, whether a difference reads it (its stand-in is then :data:`FAR`).
    """

    defines: tuple[tuple[tuple[str, str], ...], ...]
    steps: tuple[tuple[str, int, int], ...]
    skips: tuple[bool, ...]
    cutters: tuple[bool, ...]

    @property
    def key(self) -> tuple:
        return (self.defines, self.steps, self.skips, self.cutters)


def stack_shape(stack: Stack, uniforms: list[dict]) -> StackShape:
    """The shape of ``stack`` whose operands' packs have ``uniforms`` (``GPUPack.uniforms`` each)."""
    margins = skip_margins(stack)
    cutters = [False] * len(stack.operands)
    for step in stack.steps:
        if step.operation == "difference":
            cutters[step.operand] = True
    # A cutter that is also read by a positive step keeps one stand-in: none (it is always evaluated).
    positive = {0} | {s.operand for s in stack.steps if s.operand is not None and s.operation != "difference"}
    skips = [m is not None and not (cutters[i] and i in positive) for i, m in enumerate(margins)]
    return StackShape(
        defines=tuple(tuple(sorted(query_defines(u).items())) for u in uniforms),
        steps=tuple((s.operation, -1 if s.operand is None else int(s.operand), SHELL_SIDES.get(s.side, 0))
                    for s in stack.steps),
        skips=tuple(skips),
        cutters=tuple(cutters),
    )


def stack_interface(iface: ProgramInterface, shape: StackShape, search_path=None) -> ProgramInterface:
    """``stack_trace``'s interface with the generated bodies of ``shape``."""
    library = resolve("lib/adf_query.glsl", search_path or [iface.path.parent], "library", iface.path.name)
    text = strip_comments(library.read_text(encoding="utf-8"))
    bodies = [(f"stack operand {i}: adf_query.glsl", operand_library(text, i, dict(d)))
              for i, d in enumerate(shape.defines)]
    bodies.append(("stack operands and steps", operand_functions(shape) + steps_function(shape)))
    out = replace(iface, generated_fragment=tuple(bodies))
    validate(out)  # the generated bodies declare nothing either
    return out


def operand_library(text: str, i: int, defines: dict) -> str:
    """The query library ``text`` renamed for operand ``i``, its uniforms and textures mapped to the stack's."""
    renamed = re.sub(r"\bADF_(\w+)", rf"ADF{i}_\1", re.sub(r"\badf_(\w+)", rf"adf{i}_\1", text))
    for name in TEXTURES:
        renamed = re.sub(rf"\btexelFetch\(\s*adf{i}_{name[4:]}\s*,", f"adf{i}_fetch_{name[4:]}(", renamed)
    head = [f"#define ADF{i}_{k[4:]} {v}" for k, v in defines.items()]
    for name, (row, component) in UNIFORM_ROWS.items():
        field = f"stack.{row}[{i}]" + (f".{component}" if component else "")
        head.append(f"#define adf{i}_{name[4:]} ({field})")
    for name, (row, component, rank) in TEXTURES.items():
        shared = "stack_" + name[4:]
        offset = f"ivec2(0, stack.{row}[{i}].{component})" if rank == 2 else \
            f"ivec3(0, 0, stack.{row}[{i}].{component})"
        head.append(f"vec4 adf{i}_fetch_{name[4:]}(ivec{rank} c, int lod) "
                    f"{{ return texelFetch({shared}, c + {offset}, lod); }}")
    return "\n".join(head) + "\n" + renamed


def operand_functions(shape: StackShape) -> str:
    """Per operand ``stack_operand{i}``, and ``stack_begin_ray``: the bit mask of the operands whose boxes a ray
    meets (no mutable globals: Blender's Metal backend does not take them)."""
    out = []
    for i, (skip, cutter) in enumerate(zip(shape.skips, shape.cutters, strict=True)):
        bound = FAR if cutter else f"(stack.op_f[{i}].w + length(q) * stack.op_f[{i}].x) * stack.op_f[{i}].z"
        skip_code = (
            f"  vec3 q = max(max(stack.op_box_lo[{i}].xyz - u, u - stack.op_box_hi[{i}].xyz), vec3(0.0));\n"
            f"  if ((meets & {1 << i}) == 0 || max(q.x, max(q.y, q.z)) > 0.0) {{\n"
            f"    leaf_level = -1;\n    return {bound};\n  }}\n" if skip else "")
        out.append(
            f"float stack_operand{i}(vec3 p, int meets, inout int probes, out int leaf_level)\n{{\n"
            f"  vec3 u = (stack.op_to_u[{i}] * vec4(p, 1.0)).xyz;\n{skip_code}"
            f"  int level = 1;\n"
            f"  return adf{i}_distance(u, level, leaf_level, probes) * stack.op_f[{i}].z;\n}}\n")
    meets = "".join(
        f"  {{\n    vec3 o = (stack.op_to_u[{i}] * vec4(ro, 1.0)).xyz;\n"
        f"    vec3 d = (stack.op_to_u[{i}] * vec4(rd, 0.0)).xyz;\n    float a, b;\n"
        f"    mask |= intersect_box(o, d, stack.op_box_lo[{i}].xyz, stack.op_box_hi[{i}].xyz, a, b) ? {1 << i} : 0;\n"
        f"  }}\n" for i, skip in enumerate(shape.skips) if skip)
    out.append(f"int stack_begin_ray(vec3 ro, vec3 rd)\n{{\n  int mask = 0;\n{meets}  return mask;\n}}\n")
    return "\n".join(out)


def lazy_operands(shape: StackShape) -> set[int]:
    """Operands read once, by a boolean: those a ray may leave unread where they cannot change the result."""
    reads: dict[int, int] = {}
    for operation, operand, _side in shape.steps:
        if operand >= 0:
            reads[operand] = reads.get(operand, 0) + (1 if operation in BOOLEANS else 2)
    return {i for i, n in reads.items() if n == 1 and i != 0}


def steps_function(shape: StackShape) -> str:
    """``stack_field(p, t, meets, probes, leaf_level, cv, ct)``: the base, then every step, unrolled.

    ``leaf_level`` is the level of the operand nearest its own surface (the level view's colour). Along a ray,
    ``cv[i]``/``ct[i]`` keep operand ``i``'s last value and where (ray parameter, stack u) it was read. An
    operand read once, by a boolean (:func:`lazy_operands`), is read again only where it can matter: its value
    at ``t`` lies within ``cv[i] +- |t - ct[i]| * stack_f.z`` (its Lipschitz bound, in mesh units per u), and
    where that interval shows that the step returns the running field unchanged (a union whose operand is at
    least ``1.5 blend`` above it, an intersection whose operand is below, a cutter that is above ``-f``), the
    step's result is exact without the read. So the shortcut changes no value: near the surface each ray reads
    the operands that form it, and the rest only once every so often.
    """
    n = len(shape.defines)
    lazy = lazy_operands(shape)
    lines = [f"#define STACK_N {n}",
             "float stack_field(vec3 p, float t, int meets, inout int probes, out int leaf_level,",
             "                  inout float cv[STACK_N], inout float ct[STACK_N])", "{"]
    lines += [f"  int lv{i} = -1;\n  float v{i} = 1.0e30;" for i in range(n)]
    lines.append("  v0 = stack_operand0(p, meets, probes, lv0);")
    lines.append("  float f = v0;")
    read = {0}
    for s, (operation, operand, side) in enumerate(shape.steps):
        numbers = f"stack.step_f[{s}]"
        if operand >= 0 and operand not in read:
            read.add(operand)
            # Only a read is kept (lv >= 0): a stand-in far from the box is a bound, not the value.
            fetch = (f"v{operand} = stack_operand{operand}(p, meets, probes, lv{operand}); "
                     f"if (lv{operand} >= 0) {{ cv[{operand}] = v{operand}; ct[{operand}] = t; }}")
            if operand in lazy:
                k = operand
                reach = f"abs(t - ct[{k}]) * stack.stack_f.z"
                band = f"f {'+' if operation == 'union' else '-'} 1.5 * {numbers}.x"
                test, bound = {
                    "union": (f"cv[{k}] - d{k} < {band}", f"cv[{k}] - d{k}"),
                    "intersection": (f"cv[{k}] + d{k} > {band}", f"cv[{k}] + d{k}"),
                    "difference": (f"d{k} - cv[{k}] > {band}", f"cv[{k}] - d{k}"),
                }[operation]
                lines.append(f"  float d{k} = {reach};")
                lines.append(f"  if ({test}) {{ {fetch} }}\n  else {{ v{k} = {bound}; }}")
            else:
                lines.append(f"  {fetch}")
        if operation in BOOLEANS:
            lines.append(f"  f = {STEP_FUNCTIONS[operation]}(f, v{operand}, {numbers}.x);")
        elif operation == "offset":
            lines.append(f"  f = stack_offset(f, {numbers}.y);")
        elif operation == "shell":
            lines.append(f"  f = stack_shell(f, {numbers}.z, {side});")
        else:
            lines.append(f"  f = stack_morph(f, v{operand}, {numbers}.w);")
    lines.append("  cv[0] = v0;\n  ct[0] = t;")
    lines.append("  leaf_level = lv0;\n  float nearest = abs(v0);")
    for i in sorted(read - {0}):
        lines.append(f"  if (lv{i} >= 0 && abs(v{i}) < nearest) {{ nearest = abs(v{i}); leaf_level = lv{i}; }}")
    lines += ["  return f;", "}", ""]
    return "\n".join(lines)


def example_interfaces(iface: ProgramInterface, search_path=None) -> list[tuple[str, ProgramInterface]]:
    """``(label, interface)`` of shapes that together use every step and every query path: what
    ``blender_info.compile_all`` compiles (a stack's real shapes are compiled when drawn)."""
    from .query_paths import every_variant

    variants = [dict(v) for v in every_variant()]
    steps = (("union", 1, 0), ("difference", 2, 0), ("intersection", 3, 0), ("offset", -1, 0), ("shell", -1, 2),
             ("morph", 1, 0))
    out = []
    for start in range(0, len(variants), 4):
        group = variants[start:start + 4]
        group += variants[:4 - len(group)]
        shape = StackShape(tuple(tuple(sorted(d.items())) for d in group), steps, (True, True, False, True),
                           (False, False, True, False))
        label = f"{STACK_PROGRAM}[operands {start}..{start + 3} of the query variants, every step]"
        out.append((label, stack_interface(iface, shape, search_path)))
    return out
