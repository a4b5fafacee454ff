"""Field operations on ADFs (pure numpy, no bpy): combine, offset, shell, morph, and bake into a new ADF.

One module per operation, each with one entry function and its options, the
way OpenVDB's ``tools/`` are laid out:

=================  =====================================================  ==========================
module             entry                                                  field
=================  =====================================================  ==========================
:mod:`.operand`    :class:`Operand` (an ADF under a 4x4 transform)        the ADF's reconstruction
:mod:`.boolean`    :func:`combine` union / intersection / difference      min / max, or smooth (blend)
:mod:`.offset`     :func:`offset` grow (> 0) or shrink (< 0)              ``f - r``
:mod:`.shell`      :func:`shell` hollow inward / outward / centred        slab around the surface
:mod:`.round`      :func:`round_off` out by a radius and back in          the grown surface's distance
:mod:`.morph`      :func:`morph` between two fields                       ``(1 - t) a + t b``
:mod:`.bake`       :func:`bake` a field into a new adaptive ADF           the core builder's stages
=================  =====================================================  ==========================

Every field is a :class:`.field.Field`: ``signed(points)`` (negative inside)
and ``bounds()`` (a box the surface lies in). Each operation is 1-Lipschitz
in its operands' values, so a combined field is no steeper than its
steepest operand and a sphere tracer's step and the builder's crossing test
stay as valid on it as on the ADFs it reads. Bad options raise :class:`~adf_addon.core.errors.ParameterError`
with what is wrong; nothing is built until every option is checked.
"""

from .bake import bake
from .boolean import combine
from .field import Field
from .morph import morph
from .offset import offset
from .operand import Operand
from .round import round_off
from .shell import shell

__all__ = ["Field", "Operand", "bake", "combine", "morph", "offset", "round_off", "shell"]
