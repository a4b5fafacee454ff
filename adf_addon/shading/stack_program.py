"""The stack tracer's program for one stack's shape: the query library for any operand, and the steps.

``shaders/stack_trace.program.json`` declares what never changes: the shared samplers
(:data:`adf_addon.gpu.stack_pack.SHARED`), the ``TraceParams`` block of the single-ADF tracer and the
``StackParams`` block (per operand: its pack's uniforms, its texture bases, its matrix and box; per step: its
numbers). What depends on the stack is generated here and goes in before ``stack_trace.frag.glsl``:

- ``shaders/lib/adf_query.glsl`` with a runtime operand index (:func:`operand_library`), compiled for the
  union of the operands' query paths (:mod:`.query_paths`). One copy serves every operand: a CPU rasteriser
  (llvmpipe) runs both sides of every branch, so per-operand copies behind branches would all run at every
  step, while a loop runs only as often as some pixel of its group needs it;
- ``stack_read`` / ``stack_read_leaf`` (one operand's field at a point, and the leaf to keep along the ray),
  ``stack_outside`` / ``stack_bound`` (where an operand may be stood in for, and by what:
  :func:`adf_addon.fields.stack.skip_margins`), ``stack_begin_ray`` (which boxes a ray meets, and where);
- ``stack_trip``: the field at one point of the march with at most one read, the steps unrolled, first on bounds
  of the operands' values (which operands can change the result here?), then on the values
  (:func:`trip_function`); ``stack_field``: the same reading every needed operand in one call, for the normal's
  central differences (:func:`steps_function`).

The shape (the step operations, which operands they read, the operands' query paths) is compiled in; every
number (matrices, blend radii, distances, thicknesses, t) is a uniform, so moving an operand or scrubbing t
redraws without a compile.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace

from ..fields.stack import BOOLEANS, Stack, skip_margins
from ..gpu.stack_pack import BASES, UNIFORM_SLOTS, VOLUMES
from .glsl_scan import strip_comments
from .interface import ProgramInterface, resolve, validate
from .query_paths import query_defines

#: ``ADF_QUERY_PATHS`` and friends of each operand, then the stack's steps: what a compiled program depends on.
#: Step codes: the GLSL operation of each step (``stack_trace.frag.glsl``'s ``stack_step_*``).
STEP_FUNCTIONS = {"union": "stack_union", "intersection": "stack_intersection", "difference": "stack_difference",
                  "offset": "stack_offset", "shell": "stack_shell", "morph": "stack_morph"}
#: Shell sides in ``stack_shell``'s ``side`` argument.
SHELL_SIDES = {"inward": 0, "outward": 1, "centred": 2}
#: The per-operand uniforms of the query library and where ``StackParams`` holds them: the integer ones in
#: the rows :mod:`adf_addon.gpu.stack_pack` fills, the two floats in ``op_f`` (size, sheet half thickness,
#: then the scale and the stand-in level :mod:`.stack_params` writes).
UNIFORM_ROWS = {**UNIFORM_SLOTS, "adf_size": ("op_f", 0), "adf_sheet_half": ("op_f", 1)}
#: The program's name (``shaders/stack_trace.program.json``).
STACK_PROGRAM = "stack_trace"
#: A cutter's stand-in far from its box: larger than any distance, so ``max(f, -g)`` is ``f`` there.
FAR = "1.0e30"
#: The cone pass (``shaders/stack_cone``): one ray per block of this many pixels a side starts the block's rays.
CONE_BLOCK = 4
#: Its trips at most (a block whose cone never nears the surface in as many starts its rays where it stopped).
CONE_TRIPS = 32
#: It stops where the field's ball is no larger than this many times the cone's radius (tuned: see
#: ``docs/benchmarks/stack.md``).
CONE_STOP = 1.5
#: The cone pass's program (``shaders/stack_cone.program.json``).
CONE_PROGRAM = "stack_cone"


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
    paths = search_path or [iface.path.parent]
    text = "".join(strip_comments(resolve(f"lib/{name}", paths, "library", iface.path.name).read_text(encoding="utf-8"))
                   for name in ("adf_query.glsl", "adf_leaf.glsl"))
    bodies = [("adf_query.glsl and adf_leaf.glsl for any operand", operand_library(text, shape_defines(shape))),
              ("stack operands and steps", operand_functions(shape) + steps_function(shape) + gradient_function(shape)
               + trip_function(shape))]
    out = replace(iface, generated_fragment=tuple(bodies))
    validate(out)  # the generated bodies declare nothing either
    return out


def without_sheets(shape: StackShape) -> bool:
    """Whether no operand of ``shape`` has sheet leaves: every operand's field is then its corners' trilinear (the
    leaf solve, gradient normals) and a lower bound of the distance to its surface (the cone pass)."""
    return shape_defines(shape)["ADF_SHEETS"] == "0"


def uses_cone(shape: StackShape) -> bool:
    """Whether the hosts run the cone pass for ``shape``: not with an operand of sheet leaves, whose field is no
    lower bound of the distance to its shell between lattice planes (the tracer finds those sheets by the order of
    its own steps, which a start elsewhere changes); the tracer then starts every ray at its box entry."""
    return without_sheets(shape)


def cone_target_size(viewport) -> tuple[int, int]:
    """(width, height) of the cone pass's target for ``viewport`` (x, y, width, height): one texel per block."""
    return max(1, math.ceil(viewport[2] / CONE_BLOCK)), max(1, math.ceil(viewport[3] / CONE_BLOCK))


def shape_defines(shape: StackShape) -> dict:
    """The library's defines for every operand at once: the union of their query paths, normal formats, sheets."""
    merged = {"ADF_QUERY_PATHS": 0, "ADF_NORMAL_FORMATS": 0, "ADF_SHEETS": 0}
    for defines in shape.defines:
        for name, value in defines:
            merged[name] |= int(value)
    return {name: str(value) for name, value in merged.items()}


#: A library function's definition: a return type at the line's start, then its ``adf_`` name.
_DEFINITION = re.compile(r"^(\s*(?:void|bool|int|uint|float|[iu]?vec[234])\s+)(adf_\w+)\s*\(", re.M)


def operand_library(text: str, defines: dict) -> str:
    """The query library ``text`` for a runtime operand index.

    Every library function takes ``int stack_op`` first and passes it on; the uniforms are macros reading row
    ``stack_op`` of ``StackParams``; each ``texelFetch`` of a library texture reads the shared texture at the
    operand's base. Nothing else changes, so the library's own tests (conformance, the query model) cover it.
    """
    names = sorted({m.group(2) for m in _DEFINITION.finditer(text)}, key=len, reverse=True)
    text = _DEFINITION.sub(lambda m: f"{m.group(1)}{m.group(2)}@(", text)
    text = re.sub(r"\b(" + "|".join(names) + r")\s*\(", r"\1(stack_op, ", text)
    text = re.sub(r"(adf_\w+)@\(", r"\1(int stack_op, ", text)
    text = re.sub(r"\((int stack_op|stack_op), \s*\)", r"(\1)", text)
    for name in BASES:
        text = re.sub(rf"\btexelFetch\(\s*{name}\s*,", f"adf_fetch_{name[4:]}(stack_op, ", text)
    head = [f"#define {k} {v}" for k, v in defines.items()]
    for name, (row, component) in UNIFORM_ROWS.items():
        head.append(f"#define {name} (stack.{row}[stack_op]" + (f".{'xyzw'[component]})" if component is not None
                                                               else ")"))
    for name, (row, component) in BASES.items():
        base = f"stack.{row}[stack_op].{'xyzw'[component]}"
        rank, offset = (3, f"ivec3(0, 0, {base})") if name in VOLUMES else (2, f"ivec2(0, {base})")
        head.append(f"vec4 adf_fetch_{name[4:]}(int stack_op, ivec{rank} c, int lod) "
                    f"{{ return texelFetch(stack_{name[4:]}, c + {offset}, lod); }}")
    return "\n".join(head) + "\n" + text


def _begin_ray_operand(k: int, cutter: bool) -> str:
    """``stack_begin_ray``'s lines for operand ``k`` (unrolled: constant indices keep the arrays in registers)."""
    lines = [f"  meets = intersect_box((stack.op_to_u[{k}] * vec4(ro, 1.0)).xyz,",
             f"                        (stack.op_to_u[{k}] * vec4(rd, 0.0)).xyz,",
             f"                        stack.op_box_lo[{k}].xyz, stack.op_box_hi[{k}].xyz, a, b);",
             f"  mask |= meets ? {1 << k} : 0;",
             f"  enter[{k}] = meets ? vec2(a, b) : vec2(STACK_BIG);"]
    if not cutter:  # the combined surface lies within the boxes of the operands that are not cutters
        lines += ["  first = meets ? min(first, a) : first;", "  last = meets ? max(last, b) : last;"]
    return "\n".join(lines) + "\n"


def operand_functions(shape: StackShape) -> str:
    """``stack_read(i, p)``: operand ``i``'s field at a stack point (one query); ``stack_outside(i, q, meets)``
    and ``stack_bound(i, q)`` (``q``: the point's gap to the operand's box): where it may be stood in for, and
    by what (no fetch); ``stack_begin_ray``: the
    bit mask of the operands whose boxes a ray meets."""
    skips = sum(1 << i for i, skip in enumerate(shape.skips) if skip)
    cutters = sum(1 << i for i, cutter in enumerate(shape.cutters) if cutter)
    leaf_solve = int(without_sheets(shape))
    n = len(shape.defines)
    begin_ray_operands = "".join(_begin_ray_operand(k, shape.cutters[k]) for k in range(n))
    empty_operands = "".join(f"  span[{k}] = vec4(0.0, 0.0, -STACK_BIG, -STACK_BIG);\n"
                             f"  at[{k}] = vec2(0.0, -STACK_BIG);\n" for k in range(n))
    hit_bounds = "".join(f"  ct[{k}] = clamp(t, span[{k}].z, max(span[{k}].w, span[{k}].z));\n"
                         f"  cv[{k}] = 0.5 * (span[{k}].x + span[{k}].y);\n"
                         f"  cr[{k}] = 0.5 * (span[{k}].y - span[{k}].x);\n" for k in range(n))
    return f"""const int STACK_N = {n};
const int STACK_BLOCK = {CONE_BLOCK};
const int STACK_CONE_TRIPS = {CONE_TRIPS};
const float STACK_CONE_STOP = {CONE_STOP:.6f};
const int STACK_SKIPS = {skips};
const int STACK_CUTTERS = {cutters};
#define STACK_LEAF_SOLVE {leaf_solve}
/* What a ray keeps of its reads before the first (stack_trip): every operand unbounded, no leaf kept. */
void stack_empty_state(out vec4 span[STACK_N], out vec2 at[STACK_N], out StackLeaf kept)
{{
{empty_operands}  kept.lo = vec4(0.0);
  kept.hi = vec4(0.0);
  kept.l0 = vec3(0.0);
  kept.l1 = vec3(0.0);
  kept.ta = 1.0;
  kept.tb = -1.0;
  kept.level = 0;
  kept.operand = 0;
}}
/* The bounds of every operand at a hit, from its span (stack_trip), for the normal (stack_gradient, stack_field):
 * each operand's value at ct[k], the span's end nearest t, lies within cr[k] of cv[k] (its corners' range). */
void stack_hit_bounds(float t, vec4 span[STACK_N], out float cv[STACK_N], out float cr[STACK_N], out float ct[STACK_N])
{{
{hit_bounds}}}
/* Operand i's field at u (its own u space, in mesh units), and the leaf it read: its corners and level. */
float stack_read(int i, vec3 u, inout int probes, out int leaf_level, out vec4 lo, out vec4 hi)
{{
  int level = 1;
#if STACK_LEAF_SOLVE  /* no sheet leaves: the field is the leaf's trilinear (as adf_distance computes it) */
  adf_leaf_at(i, u, level, probes, lo, hi);
  leaf_level = level;
  float d = trilinear(lo, hi, adf_local(i, u, level)) + length(u - clamp(u, 0.0, 1.0)) * stack.op_f[i].x;
#else
  lo = vec4(0.0);
  hi = vec4(0.0);
  float d = adf_distance(i, u, level, leaf_level, probes);
#endif
  return d * stack.op_f[i].z;
}}
/* Operand i's field at ray parameter t of its ray (o, d in its u space), and its leaf there to keep along the
 * ray (StackLeaf): the ray's span through the leaf's cell, and its coordinates in the cell along the ray. */
float stack_read_leaf(int i, float t, vec3 o, vec3 d, inout int probes, out StackLeaf leaf)
{{
  vec3 u = o + t * d;
  int level;
  vec4 lo, hi;
  float value = stack_read(i, u, probes, level, lo, hi);
  leaf.level = level;
  leaf.operand = i;
  float own = value / stack.op_f[i].z;
#if STACK_LEAF_SOLVE
  float cells = float(1 << level);
  vec3 cell = vec3(adf_leaf_cell(i, u, level));
  vec3 sgn = vec3(greaterThanEqual(d, vec3(0.0))) * 2.0 - 1.0;
  vec2 span = adf_cell_span(i, o, 1.0 / (sgn * max(abs(d), vec3(1e-20))), cell / cells, 1.0 / cells);
  /* outside the operand's cube its field is not the leaf's trilinear: a point read */
  bool point = any(lessThan(u, vec3(0.0))) || any(greaterThan(u, vec3(1.0)));
  leaf.lo = point ? vec4(own) : lo;
  leaf.hi = point ? vec4(own) : hi;
  leaf.l0 = point ? vec3(0.0) : o * cells - cell;
  leaf.l1 = point ? vec3(0.0) : d * cells;
  leaf.ta = point ? t : min(span.x, t); /* t is in the cell; in its span too, whatever the rounding */
  leaf.tb = point ? t : max(span.y, t);
#else
  leaf.lo = vec4(own);
  leaf.hi = vec4(own);
  leaf.l0 = vec3(0.0);
  leaf.l1 = vec3(0.0);
  leaf.ta = t;
  leaf.tb = t;
#endif
  return value;
}}
vec3 stack_box_gap(int i, vec3 u)
{{
  return max(max(stack.op_box_lo[i].xyz - u, u - stack.op_box_hi[i].xyz), vec3(0.0));
}}
/* q: stack_box_gap(i, u). */
bool stack_outside(int i, vec3 q, int meets)
{{
  return ((STACK_SKIPS >> i) & 1) != 0 && (((meets >> i) & 1) == 0 || max(q.x, max(q.y, q.z)) > 0.0);
}}
float stack_bound(int i, vec3 q)
{{
  return ((STACK_CUTTERS >> i) & 1) != 0 ? {FAR} : (stack.op_f[i].w + length(q) * stack.op_f[i].x) * stack.op_f[i].z;
}}
int stack_begin_ray(vec3 ro, vec3 rd, inout float t0, inout float t1, out vec2 enter[STACK_N])
{{
  /* The operands whose boxes the ray meets, and where it enters and leaves each (STACK_BIG: never); and where it
   * can meet the surface at all: within the boxes of the operands that are not cutters (the combined surface
   * lies in their union: every step keeps it there, and an operand with no box, one a morph reads, has the whole
   * space as its box). */
  int mask = 0;
  float first = STACK_BIG;
  float last = -STACK_BIG;
  float a, b;
  bool meets;
{begin_ray_operands}  t0 = max(t0, first);
  t1 = min(t1, last);
  return mask;
}}
"""


def _bounds_step(operation: str, k: int, s: int, side: int) -> list[str]:
    """GLSL of one step on the running field's bounds ``[fl, fh]`` (and ``need``: the operands it depends on)."""
    numbers = f"stack.step_f[{s}]"
    if operation in BOOLEANS:
        g = {"difference": (f"-hi[{k}]", f"-lo[{k}]")}.get(operation, (f"lo[{k}]", f"hi[{k}]"))
        if operation == "union":  # min: the operand is no lower than f + r (f stays), or f no lower than it
            keep, drop, new = "gl >= fh + r", "fl >= gh + r", ("min(fl, gl) - 0.25 * r", "min(fh, gh)")
        else:  # max (of f and g, or of f and -g)
            keep, drop, new = "gh <= fl - r", "fh <= gl - r", ("max(fl, gl)", "max(fh, gh) + 0.25 * r")
        # How far the decision holds: the slack of its inequality (both sides may move as the ray goes on).
        slack = {"union": ("gl - fh - r", "fl - gh - r")}.get(operation, ("fl - r - gh", "gl - r - fh"))
        # A drop makes the operand the running field (negated for a cutter): the leaf solve's sole operand.
        sign = "-1.0" if operation == "difference" else "1.0"
        return [f"  r = {numbers}.x;", f"  gl = {g[0]};", f"  gh = {g[1]};", f"  keep = {keep};",
                f"  drop = {drop};", f"  need = keep ? need : (drop ? {1 << k} : need | {1 << k});",
                f"  margin = keep ? min(margin, {slack[0]}) : (drop ? min(margin, {slack[1]}) : margin);",
                f"  sole = keep ? sole : (drop ? {k} : -1);", "  shift = keep ? shift : 0.0;",
                f"  sign = keep ? sign : {sign};",
                f"  nl = keep ? fl : (drop ? gl : {new[0]});", f"  nh = keep ? fh : (drop ? gh : {new[1]});",
                "  fl = nl;", "  fh = nh;"]
    if operation == "offset":
        return [f"  fl -= {numbers}.y;", f"  fh -= {numbers}.y;", f"  shift += {numbers}.y;"]
    if operation == "shell":
        return [f"  stack_shell_bounds(fl, fh, {numbers}.z, {side});", "  sole = -1;"]
    return [f"  need |= {1 << k};", f"  stack_morph_bounds(fl, fh, lo[{k}], hi[{k}], {numbers}.w);", "  sole = -1;"]


def _value_step(operation: str, k: int, s: int, side: int, gradient: bool = False) -> str:
    """GLSL of one step on the running value ``f`` (``gradient``: a ``vec4`` of the value and its gradient, through
    ``stack_ops.glsl``'s ``*_d`` functions, the operand's as ``vec4(v[k], g[k])``)."""
    numbers = f"stack.step_f[{s}]"
    d, operand = ("_d", f"vec4(v[{k}], g[{k}])") if gradient else ("", f"v[{k}]")
    if operation in BOOLEANS:
        return f"  f = {STEP_FUNCTIONS[operation]}{d}(f, {operand}, {numbers}.x);"
    if operation == "offset":
        return f"  f = stack_offset{d}(f, {numbers}.y);"
    if operation == "shell":
        return f"  f = stack_shell{d}(f, {numbers}.z, {side});"
    return f"  f = stack_morph{d}(f, {operand}, {numbers}.w);"


_DECLARATIONS = ["  float fl, fh, gl, gh, r, nl, nh, shift, sign, margin;", "  int need, sole;", "  bool keep, drop;"]


def _bounds_pass(shape: StackShape) -> list[str]:
    """The steps on the operands' bounds ``lo``/``hi``: ``need`` (the operands the result depends on), ``sole``
    (the one it equals, times ``sign`` less ``shift``, or -1) and ``margin`` (how far that decision holds)."""
    lines = ["  fl = lo[0];", "  fh = hi[0];", "  need = 1;", "  sole = 0;", "  shift = 0.0;", "  sign = 1.0;",
             "  margin = STACK_BIG;"]
    for s, (operation, operand, side) in enumerate(shape.steps):
        lines += _bounds_step(operation, operand, s, side)
    return lines


def _value_steps(shape: StackShape, exact: str, gradient: bool = False) -> list[str]:
    """The steps on the values: the operands in ``exact`` (a GLSL mask) hold theirs, the rest any value within
    their bounds (the result does not depend on them), so the field is what reading every operand would give
    (``gradient``: with the gradients ``g``, :func:`_value_step`)."""
    lines = [f"  v[{k}] = (({exact}) >> {k} & 1) != 0 ? v[{k}] : clamp(0.0, lo[{k}], hi[{k}]);"
             for k in range(len(shape.defines))]
    lines.append("  vec4 f = vec4(v[0], g[0]);" if gradient else "  float f = v[0];")
    lines += [_value_step(operation, operand, s, side, gradient)
              for s, (operation, operand, side) in enumerate(shape.steps)]
    return lines + ["  return f;", "}", ""]


def steps_function(shape: StackShape) -> str:
    """``stack_field(p, t, meets, probes, cv, ct)``: the combined field at ``p``, reading every operand it depends
    on in one call (the normal's central differences at a hit; the march reads through :func:`trip_function`).

    1. Each operand's value is bounded without a fetch: far from its box (``stack_outside``) it is its stand-in
       (``stack_bound``, exact enough by :func:`adf_addon.fields.stack.skip_margins`); otherwise it lies within
       ``cv[i] +- (cr[i] + |t - ct[i]| * stack_f.z)``: within ``cr[i]`` of ``cv[i]`` at ``ct[i]`` along the ray,
       1-Lipschitz (never read: unbounded).
    2. The steps run on those bounds. A boolean whose operand's bounds show that it returns the running field
       unchanged drops the operand; one that returns the operand unchanged drops everything before it. Either
       way its result is the same for every value within the bounds. What is left is ``need``.
    3. The operands in ``need`` are read, in a loop as long as their number (the only fetches).
    4. The steps run on the values (:func:`_value_steps`).
    """
    return _field_function(shape, "float stack_field", gradient=False)


def gradient_function(shape: StackShape) -> str:
    """``stack_gradient(p, t, meets, probes, cv, cr, ct)``: :func:`steps_function`'s field at ``p`` with its gradient
    (``vec4``: value, then the gradient in stack u, mesh units per u), for a hit's normal where several operands
    shape the field: each needed operand read once, its leaf's trilinear gradient carried into stack space by its
    matrix (transposed) and through the steps by the chain rule (``stack_ops.glsl``'s ``*_d``). Central
    differences need four such evaluations of every operand; this one read each. Without a leaf solve (an operand
    with sheet leaves, whose field is not its corners' trilinear) the normal keeps the differences."""
    return _field_function(shape, "vec4 stack_gradient", gradient=True)


def _field_function(shape: StackShape, signature: str, gradient: bool) -> str:
    n = len(shape.defines)
    lines = [f"{signature}(vec3 p, float t, int meets, inout int probes, float cv[STACK_N], float cr[STACK_N],",
             "                  float ct[STACK_N])",
             "{", "  float lo[STACK_N];", "  float hi[STACK_N];", "  float v[STACK_N];", "  int known = 0;"]
    for k in range(n):  # unrolled, as everywhere an array is indexed (see _select)
        lines += [f"  {{  /* operand {k} */",
                  f"    float d = min(cr[{k}] + abs(t - ct[{k}]) * stack.stack_f.z, STACK_BIG);",
                  f"    vec3 q = stack_box_gap({k}, (stack.op_to_u[{k}] * vec4(p, 1.0)).xyz);",
                  f"    bool out_k = stack_outside({k}, q, meets);",
                  f"    v[{k}] = out_k ? stack_bound({k}, q) : cv[{k}];",
                  f"    lo[{k}] = out_k ? v[{k}] : max(cv[{k}] - d, -STACK_BIG);",
                  f"    hi[{k}] = out_k ? v[{k}] : min(cv[{k}] + d, STACK_BIG);",
                  f"    known |= out_k ? {1 << k} : 0;", "  }"]
    lines += _DECLARATIONS + _bounds_pass(shape)
    # the gradients, where asked: d(own)/d(local) * 2^level per operand u, times the scale; into stack u by the matrix
    lines += ["  need &= ~known;"] + (["  vec3 g[STACK_N];"] + [f"  g[{k}] = vec3(0.0);" for k in range(n)]
                                      if gradient else [])
    lines += [
        "  int rest = need;",
        "  for (int j = 0; j < STACK_N && rest != 0; ++j) {  /* the reads: as many trips as operands needed */",
        f"    int i = {_lowest(n, 'rest', str(n - 1))};",
        "    rest &= rest - 1;",
        "    int lv;",
        "    vec4 a, b;",
        "    vec3 u = (stack.op_to_u[i] * vec4(p, 1.0)).xyz;",
        "    float value = stack_read(i, u, probes, lv, a, b);"]
    lines += ["  " + line for line in _select(n, "i", "v[{k}]", "value")]
    if gradient:
        lines += ["    vec3 grad = stack.op_f[i].z * float(1 << lv) * (transpose(mat3(stack.op_to_u[i]))",
                  "                * trilinear_gradient(a, b, adf_local(i, u, lv)));"]
        lines += ["  " + line for line in _select(n, "i", "g[{k}]", "grad")]
    return "\n".join(lines + ["  }"] + _value_steps(shape, "need | known", gradient))


def _lowest(n: int, mask: str, otherwise: str) -> str:
    """A GLSL expression: the index of ``mask``'s lowest set bit of the first ``n``, else ``otherwise``, with no
    array (``_select``)."""
    pick = f"({mask} >> {n - 1} & 1) != 0 ? {n - 1} : {otherwise}"
    for k in reversed(range(n - 1)):
        pick = f"({mask} >> {k} & 1) != 0 ? {k} : ({pick})"
    return pick


def _select(n: int, index: str, target: str, value: str) -> list[str]:
    """GLSL writing ``value`` to ``target`` (with ``{k}`` for the element) at a runtime ``index``, without
    indexing: each element by a compile-time index, so the arrays stay registers. llvmpipe keeps a local array that
    is indexed at run time anywhere (a loop counter included: it does not unroll these loops) in memory for its
    whole life, every access a gather or scatter of the lanes; with every loop over the operands unrolled, the
    4-operand frame took about a fifth less (``docs/architecture.md``, the live operation stack)."""
    return [f"  {target.format(k=k)} = {index} == {k} ? {value} : {target.format(k=k)};" for k in range(n)]


def trip_function(shape: StackShape) -> str:
    """``stack_trip(ro, rd, t, meets, enter, probes, leaf_level, span, at, last, one, pending)``: the combined field
    at ray parameter ``t`` (ray ``ro + t rd``, stack u) with one fetch.

    What a ray keeps of its reads, small because llvmpipe carries a loop's state through memory once it outgrows
    the registers (measured): per operand ``span[k]`` = (lowest corner, highest corner, t_in, t_out) of the leaf
    read last (mesh units), which bounds the operand over the ray's span through that leaf, and beyond it widened by
    the distance (1-Lipschitz); ``at[k]`` = (value, t) of its last read, exact on a later trip at the same point;
    and ``last``, the whole leaf of the operand read last (``StackLeaf``), which gives that operand's value over
    its span without a fetch. Far from its box an operand is its stand-in. The steps on
    those bounds (:func:`_bounds_pass`) say what the result depends on; of those not known exactly, the first is
    read (its leaf kept); ``pending`` names the ones still unknown (0: the value returned is the field). The march
    calls it again at the same ``t`` until nothing is pending: its own loop carries the reads, for on llvmpipe a
    loop of reads inside the march costs about as much again as a read (measured), and a read may settle that
    the next operand is not needed after all.

    ``one`` is the operand the field equals here, where the bounds say so and it is the one read (its leaf is at
    hand then: the leaf solve's); ``leaf_level`` the level of the leaf read (the level view's colour).
    """
    n = len(shape.defines)
    lines = ["float stack_trip(vec3 ro, vec3 rd, float t, int meets, vec2 enter[STACK_N], inout int probes,",
             "                 out int leaf_level, inout vec4 span[STACK_N], inout vec2 at[STACK_N],",
             "                 inout StackLeaf last, out StackSole one, out int pending)",
             "{", "  float lo[STACK_N];", "  float hi[STACK_N];", "  float v[STACK_N];",
             "  vec3 p = ro + t * rd;",
             "  int known = 0;",
             "  /* the operand read last, exactly, where its leaf's span holds t */",
             "  float kept = trilinear(last.lo, last.hi, clamp(last.l0 + t * last.l1, 0.0, 1.0));",
             "  int exact = t >= last.ta && t <= last.tb ? 1 << last.operand : 0;"]
    for k in range(n):  # unrolled here: every array index a constant, so the arrays stay registers
        lines += [f"  {{  /* operand {k} */",
                  f"    vec3 q = stack_box_gap({k}, (stack.op_to_u[{k}] * vec4(p, 1.0)).xyz);",
                  f"    bool out_k = stack_outside({k}, q, meets);",
                  f"    float d = min(max(max(span[{k}].z - t, t - span[{k}].w), 0.0) * stack.stack_f.z, STACK_BIG);",
                  f"    bool here = at[{k}].y == t;  /* read at this very point, on an earlier trip */",
                  f"    bool exact_k = !out_k && (here || ((exact >> {k}) & 1) != 0);",
                  f"    v[{k}] = out_k ? stack_bound({k}, q) : (here ? at[{k}].x : kept * stack.op_f[{k}].z);",
                  f"    lo[{k}] = out_k || exact_k ? v[{k}] : max(span[{k}].x - d, -STACK_BIG);",
                  f"    hi[{k}] = out_k || exact_k ? v[{k}] : min(span[{k}].y + d, STACK_BIG);",
                  f"    known |= out_k ? {1 << k} : 0;",
                  f"    exact |= exact_k ? {1 << k} : 0;",
                  "  }"]
    lines += ["  exact &= ~known;"] + _DECLARATIONS
    lines += _bounds_pass(shape)  # pass A: what the result depends on
    lines += ["  need &= ~(known | exact);", "  int wanted = need;",
              "  /* The operand to read: one needed and not known, the one read last only if no other is (the field",
              "   * is likely to be the operand it was, and the leaf solve needs the leaf read last); where none is",
              "   * needed, the one read last again (no change). */",
              "  int others = need & ~(1 << last.operand);",
              "  int first = others != 0 ? others : need;",
              f"  int i = {_lowest(n, 'first', 'last.operand')};",
              "  float value = stack_read_leaf(i, t, (stack.op_to_u[i] * vec4(ro, 1.0)).xyz,",
              "                               (stack.op_to_u[i] * vec4(rd, 0.0)).xyz, probes, last);",
              "  vec4 c_min = min(last.lo, last.hi);",
              "  vec4 c_max = max(last.lo, last.hi);",
              "  float scale = stack.op_f[i].z;",
              "  vec4 kept_span = vec4(min(min(c_min.x, c_min.y), min(c_min.z, c_min.w)) * scale,",
              "                        max(max(c_max.x, c_max.y), max(c_max.z, c_max.w)) * scale, last.ta, last.tb);",
              "  /* known from here on */"]
    lines += _select(n, "i", "span[{k}]", "kept_span") + _select(n, "i", "at[{k}]", "vec2(value, t)")
    lines += _select(n, "i", "v[{k}]", "value") + _select(n, "i", "lo[{k}]", "value")
    lines += _select(n, "i", "hi[{k}]", "value")
    lines += ["  exact |= 1 << i;", "  leaf_level = last.level;"]
    lines += _bounds_pass(shape)  # pass B: on what is known now, for the operand the field equals and how far
    # Pass B needs no operand pass A did not (its bounds are narrower; every step is monotone in them), but an
    # operand kept exact across trips is its corners' trilinear again, which may differ from the read by an ulp
    # and flip a decision made at its very edge: without the intersection two trips could undo each other.
    lines += ["  pending = need & wanted & ~(known | exact);",
              "  one.operand = sole == i ? sole : -1;",
              "  one.shift = shift;", "  one.sign = sign;", "  one.reach = 0.5 * margin / stack.stack_f.z;",
              "  /* A stand-in the field may be: its box is ahead, where the ray enters it (from stack_begin_ray). */",
              "  float ahead;"]
    for k in range(n):
        lines += [f"  ahead = t <= enter[{k}].y ? max(enter[{k}].x - t, 0.0) : STACK_BIG;  /* past it: never */",
                  f"  one.reach = ((known >> {k}) & 1) != 0 ? min(one.reach, ahead) : one.reach;"]
    lines += ["  /* Where the field is a stand-in's, it is at least the stand-in's floor (the level at its box) less",
              "   * the shift, until the decision changes or its box begins (one.reach): the march may jump there. */",
              "  one.floor = -STACK_BIG;"]
    lines += [f"  one.floor = sole == {k} && ((known >> {k}) & 1) != 0 && sign > 0.0 ? "
              f"stack.op_f[{k}].w * stack.op_f[{k}].z - shift : one.floor;" for k in range(n) if not shape.cutters[k]]
    return "\n".join(lines + _value_steps(shape, "exact | known"))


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
        label = f"{iface.name}[operands {start}..{start + 3} of the query variants, every step]"
        out.append((label, stack_interface(iface, shape, search_path)))
    return out
