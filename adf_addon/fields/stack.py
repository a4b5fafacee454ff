"""An operation stack: a base ADF and steps applied in order, like a modifier stack.

The live viewport draws a stack by tracing its combined field (:mod:`adf_addon.gpu.stack_pack`,
:mod:`adf_addon.shading.stack_program`); *Apply* bakes it (:func:`.bake.bake` of :meth:`Stack.field`). Both read
this one description, so what is drawn is what gets baked.

A stack holds operands (``operands[0]`` is the base: the object's own ADF, under the identity) and steps. Each
step transforms the running field ``f``:

============  ===========================================  =============================
operation     new ``f``                                    options
============  ===========================================  =============================
union         ``min(f, g)`` (smooth with ``blend`` > 0)     operand, blend
intersection  ``max(f, g)``                                 operand, blend
difference    ``max(f, -g)``                                operand, blend
offset        ``f - distance``                              distance
shell         :func:`.shell.shell` of ``f``                 thickness, side
morph         ``(1 - t) f + t g``                           operand, t
============  ===========================================  =============================

``g`` is the step's operand placed by its matrix. Every step is checked by the same entry function a bake uses
(:func:`.boolean.combine`, :func:`.offset.offset`, :func:`.shell.shell`, :func:`.morph.morph`), so bad options
raise :class:`~adf_addon.core.errors.ParameterError` before anything is drawn or built.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..core.errors import ParameterError
from .boolean import OPERATIONS as BOOLEANS
from .boolean import combine
from .field import Field
from .morph import morph
from .offset import offset
from .operand import Operand
from .shell import SIDES, shell

#: Every step operation, in the order the panel offers them.
STEP_OPERATIONS = (*BOOLEANS, "offset", "shell", "morph")
#: Operations that read an operand besides the running field.
BINARY = (*BOOLEANS, "morph")


@dataclass(frozen=True)
class Step:
    """One step of a stack.

    Attributes:
        operation: one of :data:`STEP_OPERATIONS`.
        operand: index into :attr:`Stack.operands` (>= 1) for a boolean or a morph; None otherwise.
        blend: boolean blend radius, combined-space units (0: sharp).
        distance: offset distance (> 0 grows).
        thickness: shell wall thickness (> 0).
        side: shell side, one of :data:`.shell.SIDES`.
        t: morph parameter in [0, 1].
    """

    operation: str
    operand: int | None = None
    blend: float = 0.0
    distance: float = 0.0
    thickness: float = 0.0
    side: str = "inward"
    t: float = 0.5

    def __post_init__(self):
        if self.operation not in STEP_OPERATIONS:
            raise ParameterError(f"unknown stack operation {self.operation!r}: use one of "
                                 f"{', '.join(STEP_OPERATIONS)}")
        if self.operation in BINARY and self.operand is None:
            raise ParameterError(f"a {self.operation} step needs an operand")
        if self.operation == "shell" and self.side not in SIDES:
            raise ParameterError(f"unknown shell side {self.side!r}: use one of {', '.join(SIDES)}")


@dataclass(frozen=True)
class Stack:
    """A base ADF and the steps applied to it.

    Attributes:
        operands: :class:`.operand.Operand` each, ``[0]`` the base (its matrix the identity: the combined space
            is the base's object space).
        steps: the :class:`Step` list, applied in order.
    """

    operands: tuple[Operand, ...]
    steps: tuple[Step, ...]

    def __post_init__(self):
        if not self.operands:
            raise ParameterError("a stack needs a base ADF")
        for step in self.steps:
            if step.operand is not None and not 1 <= step.operand < len(self.operands):
                raise ParameterError(f"a {step.operation} step names operand {step.operand}, but the stack has "
                                     f"operands 1..{len(self.operands) - 1}")

    def field(self) -> Field:
        """The combined field; ParameterError for the first step whose options do not fit."""
        f: Field = self.operands[0]
        for number, step in enumerate(self.steps, start=1):
            try:
                f = apply_step(f, step, self.operands)
            except ParameterError as exc:
                raise ParameterError(f"step {number} ({step.operation}): {exc}") from None
        return f

    def validate(self) -> None:
        """Raise ParameterError when a step's options do not fit (what the live overlay checks before drawing)."""
        self.field()

    @property
    def used_operands(self) -> list[int]:
        """Indices of the operands the steps read, base first, each once."""
        used = [0]
        for step in self.steps:
            if step.operand is not None and step.operand not in used:
                used.append(step.operand)
        return used


def apply_step(f: Field, step: Step, operands) -> Field:
    """``step`` applied to the running field ``f`` (its operand from ``operands``); ParameterError from the
    operation's own checks."""
    if step.operation in BOOLEANS:
        return combine(step.operation, [f, operands[step.operand]], blend=step.blend)
    if step.operation == "offset":
        return offset(f, step.distance)
    if step.operation == "shell":
        return shell(f, step.thickness, step.side)
    return morph(f, operands[step.operand], step.t)


def skip_margins(stack: Stack) -> list[float | None]:
    """Per operand: the level ``m`` beyond which the drawn field may stand in for it by a bound, or None.

    Outside the box of its sublevel set ``{g <= m}`` an operand is worth ``m`` plus the distance to that box, a
    lower bound of ``g`` (or dropped, for a difference's cutter: an upper bound). Every step is monotone in its
    operands, so the running field stays a lower bound and sphere steps stay safe; and ``m`` is large enough
    that the drawn surface does not change:

    - a sharp boolean reads ``g`` only where ``g`` is near the surface: ``m`` = 0 plus what later steps shift;
    - a smooth one blends where the operands differ by less than ``blend``, up to a quarter of it below:
      ``1.25 blend``, taken as ``1.5 blend``;
    - a later offset moves the surface ``|distance|``, a shell ``thickness``, a later blend ``1.5 blend``;
    - a morph reads ``g`` everywhere its weight is, so an operand a morph reads, or anything before a morph, is
      never replaced (None).
    """
    margins: list[float | None] = [None] * len(stack.operands)
    consumer = {0: -1}
    for s, step in enumerate(stack.steps):
        if step.operand is not None and step.operand not in consumer:
            consumer[step.operand] = s
    for operand, first in consumer.items():
        later = stack.steps[max(first, 0):] if first >= 0 else stack.steps
        if any(step.operation == "morph" for step in later):
            continue
        grow = 0.0
        for step in later:
            grow += {"offset": abs(step.distance), "shell": step.thickness}.get(step.operation, 1.5 * step.blend)
        margins[operand] = grow
    return margins
