"""The GLSL value and sampler types a shader interface may use, in one table.

Each value type knows its Blender ``gpu`` enum name, its byte size and its
alignment in the two layouts that matter:

* ``std140`` for uniform blocks (UBOs), which Blender's ``GPUUniformBuf`` and
  moderngl's uniform buffers share;
* ``std430``, which Blender's Vulkan backend uses to lay out push constants
  (and to warn above 128 bytes), so the push-constant budget is counted with it.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ValueType:
    """One GLSL value type.

    Attributes:
        glsl: GLSL spelling (``vec3``).
        blender: ``gpu.types`` enum spelling (``VEC3``).
        size: bytes of the value as the host packs it.
        align140: alignment in a std140 block (bytes).
        align430: alignment in std430 / push-constant layout (bytes).
        scalar: ``f`` float, ``i`` int, ``u`` uint, ``b`` bool (packed as int32).
        components: number of scalars (16 for mat4).
    """

    glsl: str
    blender: str
    size: int
    align140: int
    align430: int
    scalar: str
    components: int

    @property
    def is_integer(self) -> bool:
        return self.scalar in "iub"


def _vec(prefix: str, scalar: str, blender_prefix: str) -> dict[str, ValueType]:
    out = {}
    base = {"f": "float", "i": "int", "u": "uint", "b": "bool"}[scalar]
    blender_base = {"f": "FLOAT", "i": "INT", "u": "UINT", "b": "BOOL"}[scalar]
    out[base] = ValueType(base, blender_base, 4, 4, 4, scalar, 1)
    if scalar == "b":
        return out  # bvecN are not offered by Blender's create-info API
    for n, align in ((2, 8), (3, 16), (4, 16)):
        name = f"{prefix}vec{n}"
        out[name] = ValueType(name, f"{blender_prefix}VEC{n}", 4 * n, align, align, scalar, n)
    return out


VALUE_TYPES: dict[str, ValueType] = {
    **_vec("", "f", ""),
    **_vec("i", "i", "I"),
    **_vec("u", "u", "U"),
    **_vec("", "b", ""),
    # Matrices are column-major arrays of vec4-aligned columns in both layouts.
    "mat3": ValueType("mat3", "MAT3", 48, 16, 16, "f", 9),
    "mat4": ValueType("mat4", "MAT4", 64, 16, 16, "f", 16),
}

#: Blender sampler enum → GLSL sampler type.
SAMPLER_TYPES: dict[str, str] = {
    "FLOAT_BUFFER": "samplerBuffer",
    "FLOAT_1D": "sampler1D",
    "FLOAT_2D": "sampler2D",
    "FLOAT_2D_ARRAY": "sampler2DArray",
    "FLOAT_3D": "sampler3D",
    "INT_BUFFER": "isamplerBuffer",
    "INT_2D": "isampler2D",
    "INT_3D": "isampler3D",
    "UINT_BUFFER": "usamplerBuffer",
    "UINT_2D": "usampler2D",
    "UINT_3D": "usampler3D",
}

#: Interpolation qualifiers of varyings → Blender ``GPUStageInterfaceInfo`` method.
INTERPOLATIONS: dict[str, str] = {"smooth": "smooth", "flat": "flat", "noperspective": "no_perspective"}

#: Types a vertex input / fragment output / varying may have (no matrices, no bool).
ATTRIBUTE_TYPES = tuple(name for name, t in VALUE_TYPES.items() if t.scalar != "b" and not name.startswith("mat"))

#: ``depth_write`` values (Blender spelling, lower case in JSON).
DEPTH_WRITES = ("unchanged", "any", "greater", "less")

#: Blender warns when push constants exceed this many bytes (Vulkan's guaranteed minimum).
PUSH_CONSTANT_LIMIT = 128


def std_layout(types: list[ValueType], rule: str) -> tuple[list[int], int]:
    """Byte offsets of ``types`` laid out in order under ``rule`` (``std140`` | ``std430``).

    Returns ``(offsets, size)``; ``size`` is the end of the last member (not rounded).
    """
    offsets, cursor = [], 0
    for t in types:
        align = t.align140 if rule == "std140" else t.align430
        cursor = -(-cursor // align) * align
        offsets.append(cursor)
        cursor += t.size
    return offsets, cursor
