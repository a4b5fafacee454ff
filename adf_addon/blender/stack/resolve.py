"""An object's stored steps and its operands' stored ADFs as a :class:`adf_addon.fields.stack.Stack` — no bpy import.

Two readings of the same steps:

- **live** (the overlay): every step that cannot be used now — no operand (deleted), the object itself as its
  operand, an operand without an ADF, options the operation refuses — is left out and named in
  :attr:`Resolved.problems`; the rest still draws;
- **strict** (*Apply*): the first such step is an error (:class:`~adf_addon.core.errors.ParameterError`), and
  nothing is baked or changed.

Operands sit in the object's space: ``object.matrix_world⁻¹ · operand.matrix_world``, read at every draw, so
moving an operand moves it in the picture. An operand used by several steps (or several operands sharing one
mesh) reads its ADF once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from ...core.errors import ADFError, ParameterError
from ...fields.operand import Operand
from ...fields.stack import Stack, Step, apply_step
from .. import store


@dataclass
class Resolved:
    """What the steps amount to now.

    Attributes:
        stack: the stack of the usable steps (None: no ADF on the object itself, or no usable step).
        meshes: per operand, the mesh data-block its ADF is read from (``[0]``: the object's own).
        problems: ``(step number, message)`` of each step left out (live) — empty when strict.
    """

    stack: Stack | None
    meshes: list = field(default_factory=list)
    problems: list = field(default_factory=list)


def step_of(item, operand_index: int | None) -> Step:
    """The :class:`Step` of one stored ``ADFStackStep`` (its operand at ``operand_index``)."""
    operation = item.operation.lower()
    return Step(operation, operand_index if operation in ("union", "intersection", "difference", "morph") else None,
                blend=float(item.blend), distance=float(item.distance), thickness=float(item.thickness),
                side=item.side.lower(), t=float(item.t))


def enabled_steps(obj) -> list:
    """``(number, item)`` of the object's enabled steps (1-based numbers, as the panel shows them)."""
    stack = getattr(obj, "adf_stack", None)
    if stack is None:
        return []
    return [(i + 1, item) for i, item in enumerate(stack.steps) if item.enabled]


def relative_matrix(obj, operand) -> np.ndarray:
    """(4, 4) float64: the operand's object space into ``obj``'s."""
    world = np.array(obj.matrix_world, dtype=np.float64)
    other = np.array(operand.matrix_world, dtype=np.float64)
    try:
        return np.linalg.solve(world, other)
    except np.linalg.LinAlgError:
        raise ParameterError(f"'{obj.name}' has a singular transform (a zero scale)") from None


def resolve(obj, strict: bool = False, load=None) -> Resolved:
    """The stack of ``obj``'s enabled steps (see the module docstring).

    Args:
        load: ``load(mesh) -> ADF | None`` (default :func:`.store.load_adf`; the overlay passes a cached one).

    Raises:
        ParameterError: ``strict`` and a step cannot be used (the message names the step), or the object has
            no ADF of its own.
        StorageError: the object's own ADF is damaged.
    """
    load = load or store.load_adf
    base = load(obj.data)
    if base is None:
        if strict:
            raise ParameterError(f"'{obj.name}' has no ADF: build it before applying its stack")
        return Resolved(None)
    operands, meshes, steps, problems = [Operand(base, name=obj.name)], [obj.data], [], []
    index_of: dict = {}
    field = operands[0]
    for number, item in enabled_steps(obj):
        kept = len(operands)
        try:
            index = None
            if item.operation in ("UNION", "INTERSECTION", "DIFFERENCE", "MORPH"):
                index = _operand_index(obj, item, operands, meshes, index_of, load)
            step = step_of(item, index)
            field = apply_step(field, step, operands)  # the operation's own checks, on the steps kept so far
        except (ParameterError, ADFError) as exc:
            message = f"step {number} ({item.operation.lower()}): {exc}"
            if strict:
                raise ParameterError(message) from None
            problems.append((number, message))
            # A left-out step's new operand goes too: nothing reads it, so nothing uploads or bounds it.
            del operands[kept:], meshes[kept:]
            index_of = {k: v for k, v in index_of.items() if v < kept}
            continue
        steps.append(step)
    if not steps:
        return Resolved(None, meshes[:1], problems)
    return Resolved(Stack(tuple(operands), tuple(steps)), meshes, problems)


def _operand_index(obj, item, operands, meshes, index_of, load) -> int:
    other = item.operand
    if other is None:
        raise ParameterError("no operand (pick a mesh object; a deleted one leaves the step empty)")
    if other == obj:
        raise ParameterError(f"the operand '{other.name}' is the object itself")
    if other.type != "MESH":
        raise ParameterError(f"the operand '{other.name}' is not a mesh object")
    key = other.name_full if hasattr(other, "name_full") else other.name
    if key in index_of:
        return index_of[key]
    adf = load(other.data)
    if adf is None:
        raise ParameterError(f"the operand '{other.name}' has no ADF: build it first")
    operands.append(Operand(adf, relative_matrix(obj, other), name=other.name))
    meshes.append(other.data)
    index_of[key] = len(operands) - 1
    return index_of[key]


def stored_pack(mesh, adf):
    """The mesh's stored GPU pack as :func:`adf_addon.gpu.stack_pack.stack_pack` reads it (textures copied out of
    the ID properties), or a fresh pack of ``adf`` when none is stored."""
    stored = store.load_pack(mesh, copy=True)
    if stored is None:
        from ...gpu import pack

        return pack(adf)
    return SimpleNamespace(textures=stored.textures, uniforms=stored.uniforms,
                           layout=stored.extra.get("layout", "brick"),
                           trace_bounds=stored.extra.get("trace_bounds") or None)
