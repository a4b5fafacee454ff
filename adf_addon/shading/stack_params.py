"""The numbers of one stack draw: the stack's cube, the ``StackParams`` block and the ``TraceParams`` block.

Both hosts (moderngl, :mod:`adf_addon.gl.stack_renderer`; Blender, the overlay) call :func:`stack_frame` once
per draw with the operands' current matrices and the steps' current numbers; nothing here compiles or
uploads, so an animated blend radius or a moved operand costs a frame only.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from ..fields.operand import placed_box
from ..fields.stack import Stack, skip_margins
from ..gpu.stack_pack import MAX_OPERANDS, ROW_MEMBERS, StackPack
from ..gpu.trace_bounds import box_for
from . import camera as cam
from .trace_settings import MAX_ITER_LIMIT, TraceSettings, trace_block

#: Steps one stack may hold (``StackParams.step_f``).
MAX_STEPS = 16
#: The stack's cube is its field's box padded by this fraction of its largest side (as a mesh build's cube).
CUBE_PAD = 0.05
#: The stack tracer's iteration cap is this many times the settings' (the single-ADF tracer's): where no single
#: operand is the field (a blend, a cut's wall seen along it) it takes sphere steps, and a ray grazing a cut wall
#: steps by its distance to the wall (measured on a 4-operand stack at level 7 from above, 512^2: 1,103 rays
#: capped at 64, 52 at 256, IoU against the bake 0.979 -> 0.996). The cap counts the march's trips: a step, or
#: one more read at the same point.
STACK_ITERATIONS = 4
#: A box that stands in for "never replace this operand": every point is inside it.
NO_SKIP_BOX = (np.full(3, -1.0e30), np.full(3, 1.0e30))


@dataclass(frozen=True)
class StackFrame:
    """One draw's numbers.

    Attributes:
        origin: (3,) float64 low corner of the stack's cube, base object space.
        size: the cube's side, mesh units.
        box: ``(lo, hi)`` (3,) each: the combined surface's box in the cube's u space.
        stack_block: ``StackParams`` member values.
        finest: the finest cell of the stack (the smallest operand's, in stack units).
        kind: ``surface`` when any operand is a surface ADF (its step safety), else ``global``.
    """

    origin: np.ndarray
    size: float
    box: tuple[np.ndarray, np.ndarray]
    stack_block: dict
    finest: float
    kind: str

    def as_adf(self):
        """What :func:`.trace_settings.trace_block` reads of an ADF: the cube, its kind and finest cell."""
        return SimpleNamespace(origin=self.origin, size=self.size, kind=self.kind, finest_cell=self.finest)

    def trace_block(self, settings: TraceSettings, camera: cam.Camera, viewport, depth_camera=None) -> dict:
        """``TraceParams`` for this stack, rays starting at the combined surface's box."""
        adf = self.as_adf()
        lo, hi = self.box
        rows = [[settings.iso + settings.eps_mesh(adf), *lo, *hi]]
        block = trace_block(settings, camera, adf, viewport, depth_camera=depth_camera, bounds=rows)
        block["max_iter"] = min(STACK_ITERATIONS * int(settings.max_iter), MAX_ITER_LIMIT)
        return block


def operand_box(stack: Stack, index: int, bounds) -> tuple[np.ndarray, np.ndarray]:
    """The box (stack space) of operand ``index``'s surface, from its pack's ``trace_bounds`` rows."""
    operand = stack.operands[index]
    lo, hi = box_for(bounds, 0.0)
    return placed_box(operand.adf.origin + lo * operand.adf.size, operand.adf.origin + hi * operand.adf.size,
                      operand.matrix)


def _padded(rows: list, fill, length: int) -> list:
    """``rows`` and then ``fill`` up to ``length`` (a UBO array's unused elements)."""
    return list(rows) + [fill] * (length - len(rows))


def stack_frame(stack: Stack, shared: StackPack, bounds: list) -> StackFrame:
    """The numbers of a draw of ``stack`` (its steps already checked: :meth:`.Stack.validate`) whose operands'
    packs are ``shared`` (their ``trace_bounds``: ``bounds``, one list of rows per operand).

    Raises:
        ParameterError: more steps than the program's block holds.
    """
    if len(stack.steps) > MAX_STEPS:
        from ..core.errors import ParameterError

        raise ParameterError(f"a stack holds at most {MAX_STEPS} steps, got {len(stack.steps)}")
    used = stack.used_operands
    boxes = [operand_box(stack, i, bounds[i]) for i in used]
    grow = sum(max(s.distance, 0.0) if s.operation == "offset" else s.thickness if s.operation == "shell"
               else s.blend for s in stack.steps)
    lo = np.min([b[0] for b in boxes], axis=0) - grow
    hi = np.max([b[1] for b in boxes], axis=0) + grow
    side = float(np.max(hi - lo)) * (1.0 + 2.0 * CUBE_PAD)
    origin = 0.5 * (lo + hi) - 0.5 * side
    u_to_stack = cam.u_to_mesh(origin, side)
    margins = skip_margins(stack)
    block = {name: _padded([row[name] for row in shared.rows], [0, 0, 0, 0], MAX_OPERANDS) for name in ROW_MEMBERS}
    finest = np.inf
    op_f, box_lo, box_hi, to_u = [], [], [], []
    for i, operand in enumerate(stack.operands):
        adf = operand.adf
        stack_to_local = np.linalg.inv(operand.matrix)
        local_to_u = np.linalg.inv(cam.u_to_mesh(adf.origin, adf.size))
        to_u.append(local_to_u @ stack_to_local @ u_to_stack)
        margin = margins[i]
        m = None if margin is None else margin / operand.scale + adf.finest_cell
        box = NO_SKIP_BOX
        if m is not None and bounds[i] and m <= max(row[0] for row in bounds[i]):
            box = box_for(bounds[i], m)
        elif m is not None:
            m = None  # above the stored ladder: no box is known to hold {g <= m}, so never replace it
        op_f.append([adf.size, shared.rows[i]["sheet_half"], operand.scale, 0.0 if m is None else m])
        box_lo.append([*box[0], 0.0])
        box_hi.append([*box[1], 0.0])
        finest = min(finest, adf.finest_cell * operand.scale)
    for name, rows in (("op_f", op_f), ("op_box_lo", box_lo), ("op_box_hi", box_hi)):
        block[name] = _padded(rows, [0.0] * 4, MAX_OPERANDS)
    block["op_to_u"] = _padded(to_u, np.eye(4), MAX_OPERANDS)
    block["step_f"] = _padded([[s.blend, s.distance, s.thickness, s.t] for s in stack.steps], [0.0] * 4, MAX_STEPS)
    kind = "surface" if any(o.adf.kind == "surface" for o in stack.operands) else "global"
    # How fast an operand's value can change along a ray, mesh units per stack u: the cube's side, over the
    # safety the tracer's steps take for the kind (a surface ADF's field is bounded only relatively).
    lipschitz = side / TraceSettings().step_scale(kind)
    block["stack_f"] = [side, 0.5 * finest / side, lipschitz, 0.0]
    box = ((lo - origin) / side, (hi - origin) / side)
    return StackFrame(origin, side, box, block, float(finest), kind)
