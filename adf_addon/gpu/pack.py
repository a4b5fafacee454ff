"""``pack(adf)``: the float textures and integer uniforms the GLSL query library reads.

Layouts (see docs/gpu-layout.md):

* ``hash`` — the seed's (Algorithm 4.1): every octree cell, interior and leaf,
  in one spatial hash keyed by (level, coordinate); QUERY walks up/down from
  the level where the ray's previous query stopped.
* ``hash_opt`` — the same table with per-home probe bounds (absent cells
  usually cost one probe) and interior jump hints (descend straight to the
  shallowest leaf level below).
* ``grid`` — a (2^G)^3 index texture resolves every point whose leaf has
  level <= G in one fetch; only the cells deeper than G are hashed (with the
  ``hash_opt`` features). About one probe per query.
* ``brick`` (default) — shared corner samples: a level-(L-2) index grid, and for
  every deeper cell its children's corners in 3^3 cubes of lattice points,
  quantised to 16 bits relative to the cell's range (``values='float32'`` keeps
  them exact); no hash, no per-leaf corner copies: about 16 B per leaf instead of ~69
  (:mod:`.bricks`).

Every pack carries all four samplers (1-texel dummies where a layout or option
does not use one) and all uniforms, so one shader interface serves all packs.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..core import lattice
from ..core.adf import ADF
from .bricks import VALUE_FORMATS, brick_normal_atlas, brick_textures
from .cells import all_cells
from .grid import DEFAULT_GRID_LEVEL, grid_texture
from .hash_table import DEFAULT_LOAD_FACTOR, build_table
from .normals import (
    LOGICAL_BYTES_PER_NORMAL,
    NORMAL_FORMATS,
    NORMAL_MODE,
    TEXELS_PER_LEAF,
    leaf_normal_texels,
    smooth_sample_normals,
)
from .sheet_masks import sheet_mask_texture
from .texture_layout import DEFAULT_WIDTH, MAX_EXACT_INT, TextureLimitError, check_exact, wrap_rows
from .trace_bounds import adf_table, read_slack

#: layout -> (coarse grid, interior jump hints, per-home probe bounds).
LAYOUT_FEATURES = {
    "hash": (False, False, False),
    "hash_opt": (False, True, True),
    "grid": (True, True, True),
}
LAYOUTS = (*LAYOUT_FEATURES, "brick")
#: What the Blender add-on stores and the tools use unless told otherwise: ``auto`` picks
#: ``brick`` (the smallest at L <= 8: 0.09-0.22x ``grid``'s GPU bytes; on llvmpipe its frames are 1.60x ``grid``'s at
#: level 6, 1.09x at 7, 1.02x at 8, surface ADFs, docs/benchmarks/render.md: memory, and the .blend size it sets, are
#: what the default is chosen for) unless its dense level-(L-2) index (8 MiB at L = 9, 64 MiB at L = 10; half that
#: in its 16-bit form, which needs bricks + coarse leaves <= 65,535) makes it larger than ``grid``.
DEFAULT_LAYOUT = "auto"
#: The ``brick`` textures that hold nothing but the ADF's samples, quantised and placed by position:
#: a store that keeps the ADF beside its pack may leave them out and make them again
#: (:func:`sample_textures`), so a sample is stored once, not once in the ADF and 2-3 times in the cubes.
SAMPLE_TEXTURES = ("adf_bricks", "adf_leaves")
#: The ``brick`` index textures :func:`sample_textures` makes with them, to check a stored pack against.
INDEX_TEXTURES = ("adf_grid", "adf_brick_info", "adf_coarse_info")


def grid_layout_bytes(adf: ADF, grid_level: int | None = None, load_factor: float = DEFAULT_LOAD_FACTOR) -> int:
    """GPU bytes of the ``grid`` layout without normals, from the octree's counts (within row padding)."""
    g = min(adf.max_level, DEFAULT_GRID_LEVEL) if grid_level is None else int(grid_level)
    hashed = int(sum(adf.cells_per_level()[g + 1:]))
    slots = max(hashed + 1, int(np.ceil(hashed / load_factor)))
    return 32 * adf.leaf_count + 16 * slots + 8 * 8 ** g


def choose_layout(adf: ADF) -> str:
    """``brick`` unless the ``grid`` layout would take fewer GPU bytes (deep, sparse ADFs)."""
    from .bricks import layout_bytes

    brick = layout_bytes(adf.max_level, adf.cells_per_level(), adf.leaves_per_level())
    return "brick" if brick <= grid_layout_bytes(adf) else "grid"
#: Sampler names, equal to ``shaders/lib/adf_query.interface.json``.
TEXTURE_NAMES = ("adf_hash", "adf_leaves", "adf_normals", "adf_grid", "adf_bricks", "adf_brick_info",
                 "adf_brick_normals", "adf_coarse_info", "adf_sheet_masks")
#: Uniform names the pack sets (the host adds ``adf_size``).
UNIFORM_NAMES = (
    "adf_max_level", "adf_hash_size", "adf_hash_width", "adf_hash_max_probes", "adf_leaves_width",
    "adf_grid_level", "adf_normal_mode", "adf_normals_width", "adf_brick_level", "adf_brick_shifts",
    "adf_sheet_split", "adf_sheet_table", "adf_sheet_half", "adf_rim_base", "adf_coarse_count", "adf_coarse_ends_lo",
    "adf_coarse_ends_hi",
)
#: The coarse ends of a pack without a 16-bit brick grid (hash and grid layouts, 32-bit grids).
NO_COARSE_ENDS = {"adf_coarse_count": 0, "adf_coarse_ends_lo": [0, 0, 0, 0], "adf_coarse_ends_hi": [0, 0, 0, 0]}


def placeholder_textures() -> dict:
    """1-texel stand-ins for every sampler of the interface (for hosts that bring their own data)."""
    out = {name: _dummy_2d() for name in TEXTURE_NAMES}
    out.update(adf_grid=_dummy_3d(), adf_bricks=_dummy_3d(), adf_brick_normals=_dummy_3d(),
               adf_coarse_info=np.zeros((1, 1, 2), dtype=np.float32), adf_sheet_masks=np.zeros((1, 1, 1), np.float32))
    return out


#: Uniforms that switch every optional path off (no grid, no bricks, no normals).
PLACEHOLDER_UNIFORMS = {
    "adf_max_level": 0, "adf_hash_size": 1, "adf_hash_width": 1, "adf_hash_max_probes": 0, "adf_leaves_width": 1,
    "adf_grid_level": -1, "adf_normal_mode": 0, "adf_normals_width": 1, "adf_brick_level": -1, "adf_brick_shifts": 0,
    "adf_sheet_split": -1, "adf_sheet_table": 0, "adf_sheet_half": 0.0, "adf_rim_base": 0, **NO_COARSE_ENDS,
}


def _dummy_2d() -> np.ndarray:
    return np.zeros((1, 1, 4), dtype=np.float32)


def _dummy_3d() -> np.ndarray:
    return np.zeros((1, 1, 1, 1), dtype=np.float32)


@dataclass
class GPUPack:
    """Textures and uniforms of one ADF for the GPU.

    Attributes:
        textures: name -> float32 array, 2D as (H, W, C), 3D as (D, H, W, C), C in {1, 2, 4}; a uint16
            array (the ``brick`` layout's quantised atlases) is an R16 unorm texture: it reads as q / 65535.
        uniforms: name -> int, everything the shader needs except ``adf_size`` (and the origin).
        bytes: GPU bytes per texture, plus ``total``.
        layout: one of :data:`LAYOUTS`.
        logical_bytes: bytes of the information content (the normals as 24-bit texels), plus ``total``.
        stats: facts for reports: leaf/cell counts, load factor, probes of stored keys, bytes per leaf.
        trace_bounds: rows ``[t, lo (3), hi (3)]``: the u-space box where the field read from these textures
            can be <= t (:mod:`.trace_bounds`), so rays start at the surface's box, not at the padded cube.
    """

    textures: dict[str, np.ndarray]
    uniforms: dict[str, int | float]
    bytes: dict[str, int]
    layout: str
    logical_bytes: dict[str, int] = field(default_factory=dict)
    stats: dict = field(default_factory=dict)
    trace_bounds: list = field(default_factory=list)


def pack(adf: ADF, normals: bool = False, layout: str = DEFAULT_LAYOUT, *, normal_format: str | None = None,
         load_factor: float = DEFAULT_LOAD_FACTOR, grid_level: int | None = None,
         texture_width: int = DEFAULT_WIDTH, values: str = "u16", brick_grid_bits: int | None = None) -> GPUPack:
    """Pack ``adf`` for the GPU.

    Args:
        normals: also build the smooth-normal texture (seed section 4.4.2).
        layout: ``auto`` (default: ``brick`` unless ``grid`` is smaller, :func:`choose_layout`), ``brick``
            (shared, quantised samples, no hash), ``hash`` (seed baseline),
            ``hash_opt`` (same table with probe bounds and jump hints) or ``grid`` (coarse index grid +
            hash of the deeper cells).
        normal_format: ``rgb8`` (24-bit, seed), ``float`` (exact continuity, 4x the bytes) or ``oct16``
            (octahedral 2 x 8 bits); default ``oct16`` for ``brick`` (the only one it takes), else ``rgb8``.
            Where ``auto`` may pick either, leave it None.
        values: ``brick`` only: ``u16`` (16 bits relative to each brick's range) or ``float32``.
        brick_grid_bits: ``brick`` only: the index grid's form, 16 or 32 bits (None: 16 where it fits).
        load_factor: fraction of hash slots used.
        grid_level: G of the ``grid`` layout (default min(L, 6)).
        texture_width: row width of the wrapped 2D textures (multiple of 8).

    Raises:
        TextureLimitError: the ADF does not fit the float textures' exactness or size limits.
    """
    if layout == "auto":
        layout = choose_layout(adf)
    if layout not in LAYOUTS:
        raise ValueError(f"layout must be one of auto, {', '.join(LAYOUTS)}, got {layout!r}")
    if normal_format is None:
        normal_format = "oct16" if layout == "brick" else "rgb8"
    if values not in VALUE_FORMATS:
        raise ValueError(f"values must be one of {', '.join(VALUE_FORMATS)}, got {values!r}")
    if layout == "brick":
        if normal_format != "oct16":
            raise ValueError(f"the brick layout stores normals as oct16, got normal_format={normal_format!r}")
        return _pack_bricks(adf, normals, values, brick_grid_bits)
    if normal_format not in NORMAL_FORMATS:
        raise ValueError(f"normal_format must be one of {', '.join(NORMAL_FORMATS)}, got {normal_format!r}")
    if adf.leaf_count > MAX_EXACT_INT:
        # Leaf indices are stored as floats in the hash and the grid; texel indices are GLSL ints.
        raise TextureLimitError(f"{adf.leaf_count} leaves: leaf indices would not be exact in float32 (limit 2^24)")
    use_grid, jump_hints, per_home_bound = LAYOUT_FEATURES[layout]
    if use_grid:
        g = min(adf.max_level, DEFAULT_GRID_LEVEL) if grid_level is None else int(grid_level)
        grid = grid_texture(adf, g)
    else:
        g, grid = -1, np.full((1, 1, 1, 2), -1.0, dtype=np.float32)

    cells = all_cells(adf, min_level=g + 1, jump_hints=jump_hints)
    table = build_table(cells, load_factor, per_home_bound=per_home_bound)
    check_exact("adf_hash", table.slots)
    hash_tex = wrap_rows(table.slots, texture_width, fill=-1.0, name="adf_hash")
    leaves = wrap_rows(adf.leaf_corner_values().reshape(-1, 4), texture_width, name="adf_leaves")

    if normals:
        normal_tex = wrap_rows(leaf_normal_texels(adf, normal_format), texture_width, name="adf_normals")
        mode = NORMAL_MODE[normal_format]
    else:
        normal_tex, mode = np.zeros((1, 1, 4), dtype=np.float32), NORMAL_MODE["none"]

    textures = {"adf_hash": hash_tex, "adf_leaves": leaves, "adf_normals": normal_tex, "adf_grid": grid,
                "adf_bricks": _dummy_3d(), "adf_brick_info": _dummy_2d(), "adf_brick_normals": _dummy_3d(),
                "adf_coarse_info": np.zeros((1, 1, 2), dtype=np.float32)}
    textures["adf_sheet_masks"], sheet_uniforms = sheet_mask_texture(adf)
    uniforms = {
        "adf_max_level": adf.max_level,
        "adf_hash_size": table.size,
        "adf_hash_width": int(hash_tex.shape[1]),
        "adf_hash_max_probes": table.max_probes,
        "adf_leaves_width": int(leaves.shape[1]),
        "adf_grid_level": g,
        "adf_normal_mode": mode,
        "adf_normals_width": int(normal_tex.shape[1]),
        "adf_brick_level": -1,
        "adf_brick_shifts": 0,
        **NO_COARSE_ENDS,
        **sheet_uniforms,
    }
    nbytes = {name: int(t.nbytes) for name, t in textures.items()}
    nbytes["total"] = sum(nbytes.values())
    logical = dict(nbytes)
    if normals:
        logical["adf_normals"] = adf.leaf_count * 8 * LOGICAL_BYTES_PER_NORMAL[normal_format]
    logical["total"] = sum(v for k, v in logical.items() if k != "total")
    stats = {
        "leaves": adf.leaf_count,
        "hashed_cells": len(cells),
        "hash_load_factor": table.load_factor,
        "stored_key_mean_probes": float(table.probes.mean()) if len(table.probes) else 0.0,
        "normal_texels_per_leaf": TEXELS_PER_LEAF[normal_format] if normals else 0,
        "bytes_per_leaf": nbytes["total"] / adf.leaf_count,
        "logical_bytes_per_leaf": logical["total"] / adf.leaf_count,
    }
    return GPUPack(textures, uniforms, nbytes, layout, logical, stats,
                   trace_bounds=adf_table(adf, read_slack(adf, quantised=False)))


def sample_textures(adf: ADF, values: str = "u16", grid_bits: int | None = None) -> dict[str, np.ndarray]:
    """The ``brick`` pack's :data:`SAMPLE_TEXTURES` of ``adf`` and its :data:`INDEX_TEXTURES`, as
    :func:`pack` makes them (bit for bit: the same code), without normals, sheet masks or trace bounds."""
    bt = brick_textures(adf, values, grid_bits)
    return {"adf_bricks": bt.atlas, "adf_leaves": bt.leaves, "adf_grid": bt.grid, "adf_brick_info": bt.info,
            "adf_coarse_info": bt.coarse_info}


def _pack_bricks(adf: ADF, normals: bool, values: str, grid_bits: int | None = None) -> GPUPack:
    """The ``brick`` layout (see :mod:`.bricks`)."""
    bt = brick_textures(adf, values, grid_bits)
    if bt.count >= 1 << 24:
        # The shader's leaf handle packs brick id, child octant and corner into a 31-bit int.
        raise TextureLimitError(f"{bt.count} bricks: more than 2^24 do not fit the shader's leaf handle")
    if normals:
        sample_normal = smooth_sample_normals(adf)
        normal_tex = wrap_rows(leaf_normal_texels(adf, "oct16", sample_normal).reshape(-1, 8)[bt.coarse_leaf]
                               .reshape(-1, 4) if bt.coarse else np.zeros((1, 4), np.float32), name="adf_normals")

        def at(points):
            keys = lattice.sample_keys(points, adf.max_level)
            idx = np.clip(np.searchsorted(adf.sample_key, keys), 0, adf.sample_count - 1)
            return sample_normal[idx]  # a point that is no sample is never read

        normal_atlas = brick_normal_atlas(bt, at)
        mode = NORMAL_MODE["oct16"]
    else:
        normal_tex, normal_atlas, mode = _dummy_2d(), _dummy_3d(), NORMAL_MODE["none"]
    textures = {
        "adf_hash": _dummy_2d(), "adf_leaves": bt.leaves, "adf_normals": normal_tex, "adf_grid": bt.grid,
        "adf_bricks": bt.atlas, "adf_brick_info": bt.info, "adf_brick_normals": normal_atlas,
        "adf_coarse_info": bt.coarse_info,
    }
    textures["adf_sheet_masks"], sheet_uniforms = _brick_sheet_masks(adf, bt, textures)
    uniforms = {
        "adf_max_level": adf.max_level, "adf_hash_size": 1, "adf_hash_width": 1, "adf_hash_max_probes": 1,
        "adf_leaves_width": int(bt.leaves.shape[1]), "adf_grid_level": -1, "adf_normal_mode": mode,
        "adf_normals_width": int(normal_tex.shape[1]),
        # Three shifts and the grid's form in one int: push constants are scarce (Blender warns above 128 bytes).
        **bt.uniforms(),
        **sheet_uniforms,
    }
    nbytes = {name: int(t.nbytes) for name, t in textures.items()}
    nbytes["total"] = sum(nbytes.values())
    logical = dict(nbytes)
    logical["total"] = nbytes["total"]
    stats = {
        "leaves": adf.leaf_count,
        "bricks": bt.count,
        "cubes": bt.cubes,
        "coarse_leaves": bt.coarse,
        "brick_grid_level": bt.grid_level,
        "brick_values": values,
        "brick_grid_bits": 16 if bt.grid16 else 32,
        "bytes_per_leaf": nbytes["total"] / adf.leaf_count,
        "logical_bytes_per_leaf": logical["total"] / adf.leaf_count,
    }
    return GPUPack(textures, uniforms, nbytes, "brick", logical, stats,
                   trace_bounds=adf_table(adf, read_slack(adf, quantised=values == "u16")))


def _brick_sheet_masks(adf: ADF, bt, textures: dict):
    """``adf_sheet_masks`` of the brick layout: each sheet or rim leaf's handle found as the shader finds it."""
    if not adf.sheet_count and not adf.rim_count:
        return sheet_mask_texture(adf)
    from types import SimpleNamespace

    from .query_model import brick_query

    probe = SimpleNamespace(textures=textures, uniforms={"adf_max_level": adf.max_level, **bt.uniforms()})

    def handle_of(leaf):
        span = np.left_shift(np.int64(1), adf.max_level - adf.leaf_level[leaf].astype(np.int64))
        centre = (adf.leaf_coord[leaf] * span[:, None] + 0.5 * span[:, None]) / float(1 << adf.max_level)
        return brick_query(probe, centre).leaf

    return sheet_mask_texture(adf, handle_of, split=bt.coarse, handles=bt.coarse + 64 * bt.count)
