"""The query paths a GPU pack uses: the compile-time defines of ``shaders/lib/adf_query.glsl`` for it.

The query library serves every layout (``hash``, ``hash_opt``, ``grid``,
``brick``) and normal format from one source, choosing at run time by the
pack's uniforms (``adf_brick_level``, ``adf_grid_level``, ``adf_normal_mode``).
A SIMD rasteriser pays for both sides of a branch whenever its lanes
disagree, and Mesa's llvmpipe for both sides of every branch, uniform ones
included: a ``grid`` pack's frames took 1.6x as long with the never-taken
brick code compiled in (issue 15). So each host compiles the tracer with only
the paths its pack uses, from the defines below; the library's defaults (all
paths) are what a host that does not specialise gets, and draw the same.

The defines are declared, with their defaults, in ``adf_query.interface.json``
(``ADF_QUERY_PATHS``, ``ADF_NORMAL_FORMATS``, and the sheet leaves' ``ADF_SHEETS``,
off by default); :func:`query_defines` reads only the pack's uniforms, so a pack
stored in a .blend gets the same program as a fresh one.
"""

from __future__ import annotations

from ..gpu.bricks import GRID16_BIT

#: ``ADF_QUERY_PATHS`` bits: the grid layout's index grid, the hash table, the brick layout with a 32-bit
#: index grid, the brick layout with a 16-bit one (``gpu/bricks.py``: a pack has one form, so one is compiled).
PATH_GRID, PATH_HASH, PATH_BRICK, PATH_BRICK16 = 1, 2, 4, 8
#: ``adf_normal_mode`` (1 rgb8, 2 float, 3 oct16) -> its ``ADF_NORMAL_FORMATS`` bit (0: no normal texture).
NORMAL_FORMAT_BITS = {0: 0, 1: 1, 2: 2, 3: 4}


def query_paths(uniforms: dict) -> int:
    """``ADF_QUERY_PATHS`` of a pack (its uniforms, ``adf_addon.gpu.pack``'s names)."""
    if int(uniforms["adf_brick_level"]) >= 0:
        return PATH_BRICK16 if int(uniforms.get("adf_brick_shifts", 0)) & GRID16_BIT else PATH_BRICK
    grid_level, max_level = int(uniforms["adf_grid_level"]), int(uniforms["adf_max_level"])
    paths = PATH_GRID if grid_level >= 0 else 0
    if grid_level < max_level:
        paths |= PATH_HASH  # cells deeper than the index grid (all of them without one) are hashed
    return paths


def every_variant() -> list[dict[str, str]]:
    """The defines of every variant a pack can get (each layout family with each normal format it takes, and
    with sheet leaves), for compiling them all once (``blender_info.compile_all``)."""
    table = [PATH_GRID, PATH_GRID | PATH_HASH, PATH_HASH]
    bricks = (PATH_BRICK, PATH_BRICK16)
    combos = [(p, n, "0") for p in table for n in (0, 1, 2, 4)] + [(p, n, "0") for p in bricks for n in (0, 4)]
    combos += [(p, 0, "1") for p in (*table, *bricks)]
    return [{"ADF_QUERY_PATHS": str(p), "ADF_NORMAL_FORMATS": str(n), "ADF_SHEETS": sheets} for p, n, sheets in combos]


def query_defines(uniforms: dict) -> dict[str, str]:
    """The defines that compile the query library for exactly the paths of a pack with ``uniforms``: its layout's
    (``ADF_QUERY_PATHS``), its normal format's (``ADF_NORMAL_FORMATS``) and the sheet leaves' where it has any
    (``ADF_SHEETS``, :func:`.interface.sheets_variant`)."""
    from .interface import sheets_variant

    mode = int(uniforms["adf_normal_mode"])
    if mode not in NORMAL_FORMAT_BITS:
        raise ValueError(f"adf_normal_mode {mode} is not one of {sorted(NORMAL_FORMAT_BITS)}")
    return {"ADF_QUERY_PATHS": str(query_paths(uniforms)), "ADF_NORMAL_FORMATS": str(NORMAL_FORMAT_BITS[mode]),
            **sheets_variant(uniforms)}
