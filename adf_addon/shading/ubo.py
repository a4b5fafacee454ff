"""Host-side packing of std140 uniform blocks (moderngl buffers and Blender ``GPUUniformBuf``).

Blocks are validated to have no implicit padding (see
:func:`adf_addon.shading.interface._block`), so a member's std140 offset is
the running sum of the sizes before it and packing is a plain concatenation.
Matrices are given row-major as nested lists / (4, 4) arrays acting on column
vectors (the project's convention) and stored column-major, as GLSL expects.
"""

from __future__ import annotations

import numpy as np

from .errors import ParameterError
from .interface import UniformBlock


def pack_block(block: UniformBlock, values: dict) -> bytes:
    """``block.size`` bytes holding ``values`` (member name → number / sequence / array).

    Raises:
        ParameterError: a member is missing, unknown, or has the wrong number of components.
    """
    unknown = set(values) - {m.name for m in block.members}
    if unknown:
        raise ParameterError(f"{block.type_name}: unknown members {sorted(unknown)}")
    out = bytearray(block.size)
    for member, offset in zip(block.members, block.offsets, strict=True):
        if member.name not in values:
            raise ParameterError(f"{block.type_name}: no value for member {member.name!r}")
        value = values[member.name]
        if member.count > 1:
            rows = list(value)
            if len(rows) != member.count:
                raise ParameterError(f"{member.name} needs {member.count} elements, got {len(rows)}")
            data = b"".join(encode_value(member.type, row, f"{member.name}[{i}]") for i, row in enumerate(rows))
        else:
            data = encode_value(member.type, value, member.name)
        out[offset:offset + member.size] = data
    return bytes(out)


def encode_value(vtype, value, name: str = "value") -> bytes:
    """Bytes of one value of :class:`ValueType` ``vtype`` in std140 form (matrices column-major)."""
    a = np.asarray(value, dtype=np.float64)
    if vtype.glsl.startswith("mat"):
        n = 4 if vtype.glsl == "mat4" else 3
        if a.shape != (n, n):
            raise ParameterError(f"{name} must be a {n}x{n} matrix, got shape {a.shape}")
        cols = np.zeros((n, 4), dtype=np.float32)
        cols[:, :n] = a.T  # column j of the matrix is row j of its transpose
        return cols.tobytes()  # mat3 columns are vec4-aligned in std140
    flat = a.reshape(-1)
    if flat.size != vtype.components:
        raise ParameterError(f"{name} needs {vtype.components} components, got {flat.size}")
    if not np.all(np.isfinite(flat)):
        raise ParameterError(f"{name} must be finite, got {value!r}")
    dtype = {"f": np.float32, "i": np.int32, "u": np.uint32, "b": np.int32}[vtype.scalar]
    if vtype.is_integer and np.any(flat != np.round(flat)):
        raise ParameterError(f"{name} must be integer, got {value!r}")
    return flat.astype(dtype).tobytes()
