"""Several ADFs' packs in one set of textures: what the stack tracer samples (``shaders/stack_trace``).

A program may bind only so many samplers (llvmpipe: 32 fragment samplers; one ADF's query library declares 9),
so a stack cannot give each operand textures of its own. Here every operand's texture of one name goes into
one shared texture:

- a 2D texture (hash, leaves, normals, brick headers, coarse leaves, sheet masks) takes the operands' arrays
  one below the other, each at a *row base*, as wide as the widest;
- a 3D texture (index grid, brick atlas, brick normals) takes them one behind the other, at a *z base*.

The stack's query library (:mod:`adf_addon.shading.stack_program`) adds an operand's bases to every texel it
fetches for it and keeps the operand's own widths and shifts, so no texel moves within its operand's block and the
packs are used as they are (their GPU stores, :mod:`.pack`), whatever their layouts. Mixed formats widen: a
texture that is 16-bit in one pack and float in another is float in all (``q / 65535``, exact), and the channel
count is the largest.

:func:`stack_pack` returns the shared textures and, per operand, the UBO rows that say where its data is and
how to read it (``stack_block``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .pack import TEXTURE_NAMES, GPUPack
from .texture_layout import TextureLimitError

#: The shared samplers, in the order of ``shaders/stack_trace.program.json``.
SHARED = {name: "stack_" + name[len("adf_"):] for name in TEXTURE_NAMES}
#: The textures that are 3D.
VOLUMES = ("adf_grid", "adf_bricks", "adf_brick_normals")
#: Each pack uniform the query library reads per operand: its ivec4 row of ``StackParams`` and component
#: (None: the uniform is a whole ivec4 row). The generated library's macros read them from there.
UNIFORM_SLOTS = {
    "adf_max_level": ("op_a", 0), "adf_hash_size": ("op_a", 1), "adf_hash_width": ("op_a", 2),
    "adf_hash_max_probes": ("op_a", 3), "adf_leaves_width": ("op_b", 0), "adf_grid_level": ("op_b", 1),
    "adf_normal_mode": ("op_b", 2), "adf_normals_width": ("op_b", 3), "adf_brick_level": ("op_c", 0),
    "adf_brick_shifts": ("op_c", 1), "adf_sheet_split": ("op_c", 2), "adf_sheet_table": ("op_c", 3),
    "adf_rim_base": ("op_d", 0), "adf_coarse_count": ("op_d", 1), "adf_coarse_ends_lo": ("op_ends_lo", None),
    "adf_coarse_ends_hi": ("op_ends_hi", None),
}
#: Where each texture's base is kept in the per-operand rows: (row name, component).
BASES = {
    "adf_hash": ("op_rows", 0), "adf_leaves": ("op_rows", 1), "adf_normals": ("op_rows", 2),
    "adf_brick_info": ("op_rows", 3), "adf_coarse_info": ("op_bases", 0), "adf_sheet_masks": ("op_bases", 1),
    "adf_grid": ("op_bases", 2), "adf_bricks": ("op_bases", 3), "adf_brick_normals": ("op_planes", 0),
}
#: The operands one stack may hold (the UBO's array length; 16 rows of 16 bytes each per operand).
MAX_OPERANDS = 8
#: GL's guaranteed sizes: the limits checked when the caller does not know its GPU's.
DEFAULT_LIMITS = {"2d": 16384, "3d": 2048}


@dataclass
class StackPack:
    """The shared textures of a stack's operands.

    Attributes:
        textures: shared sampler name (``stack_*``) -> array, 2D (H, W, C) or 3D (D, H, W, C).
        rows: per operand, the UBO values of :data:`ROW_MEMBERS` (its uniforms and its bases), and its
            ``sheet_half`` (a float uniform, which ``StackParams.op_f`` holds).
        bytes: GPU bytes of the shared textures.
    """

    textures: dict[str, np.ndarray]
    rows: list[dict]
    bytes: int


#: The per-operand integer rows of ``StackParams`` (each an ivec4 array, :data:`MAX_OPERANDS` long).
ROW_MEMBERS = ("op_a", "op_b", "op_c", "op_d", "op_ends_lo", "op_ends_hi", "op_rows", "op_bases", "op_planes")


def stack_pack(packs: list[GPUPack], limits: dict | None = None) -> StackPack:
    """One set of textures for ``packs`` (operand order kept) and each operand's rows.

    Args:
        packs: the operands' GPU packs (1..:data:`MAX_OPERANDS`).
        limits: ``{"2d": max side, "3d": max side}`` of this GPU's textures (default: GL's guaranteed ones).

    Raises:
        TextureLimitError: more operands than a stack holds, or shared textures beyond the limits (the
            message names the texture and the sizes).
    """
    if not 1 <= len(packs) <= MAX_OPERANDS:
        raise TextureLimitError(f"a stack draws 1 to {MAX_OPERANDS} ADFs, got {len(packs)}")
    limits = {**DEFAULT_LIMITS, **(limits or {})}
    textures, bases = {}, [dict() for _ in packs]
    for name in TEXTURE_NAMES:
        arrays = [np.asarray(p.textures[name]) for p in packs]
        shared, starts = _stack(arrays)
        side = max(shared.shape[:-1])
        limit = limits["3d" if name in VOLUMES else "2d"]
        if side > limit:
            raise TextureLimitError(f"the stack's {name[4:]} texture would be {side} texels along one side, "
                                    f"beyond this GPU's {limit}: use fewer or coarser operands")
        textures[SHARED[name]] = shared
        for base, start in zip(bases, starts, strict=True):
            base[name] = start
    rows = [_rows(p.uniforms, base) for p, base in zip(packs, bases, strict=True)]
    return StackPack(textures, rows, int(sum(a.nbytes for a in textures.values())))


def _stack(arrays: list[np.ndarray]) -> tuple[np.ndarray, list[int]]:
    """The arrays one after another along axis 0 (2D: rows, 3D: planes), padded to the largest other sides;
    and where each starts."""
    channels = max(a.shape[-1] for a in arrays)
    dtype = np.uint16 if all(a.dtype == np.uint16 for a in arrays) else np.float32
    cross = tuple(max(a.shape[i] for a in arrays) for i in range(1, arrays[0].ndim - 1))
    starts = np.cumsum([0] + [a.shape[0] for a in arrays])
    out = np.zeros((int(starts[-1]), *cross, channels), dtype=dtype)
    for a, start in zip(arrays, starts[:-1], strict=False):
        values = a.astype(np.float32) / 65535.0 if a.dtype == np.uint16 and dtype == np.float32 else a
        index = (slice(int(start), int(start) + a.shape[0]), *(slice(0, n) for n in a.shape[1:-1]),
                 slice(0, a.shape[-1]))
        out[index] = values
    return out, [int(s) for s in starts[:-1]]


def _rows(u: dict, base: dict) -> dict:
    """One operand's :data:`ROW_MEMBERS` values from its pack's uniforms (:data:`UNIFORM_SLOTS`) and its bases
    (:data:`BASES`); unused components are 0."""
    rows = {name: [0, 0, 0, 0] for name in ROW_MEMBERS}
    for name, (row, component) in UNIFORM_SLOTS.items():
        if component is None:
            rows[row] = list(u[name])
        else:
            rows[row][component] = u[name]
    for name, (row, component) in BASES.items():
        rows[row][component] = base[name]
    rows["sheet_half"] = float(u["adf_sheet_half"])
    return rows
