"""The tracer compiled for its pack's query paths only (issue 15's frame time) draws exactly what the
tracer with every path compiled in draws, for every layout, normal format and view mode."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, build
from adf_addon.shading import camera as cam
from adf_addon.shading.errors import ShaderInterfaceError
from adf_addon.shading.interface import load_program, with_defines
from adf_addon.shading.query_paths import (
    PATH_BRICK,
    PATH_BRICK16,
    PATH_GRID,
    PATH_HASH,
    query_defines,
    query_paths,
)
from adf_addon.shading.trace_settings import TraceSettings


@pytest.fixture(scope="module")
def adf():
    tm = trimesh.creation.torus(major_radius=1.0, minor_radius=0.35)
    return build(Mesh.from_arrays(tm.vertices, tm.faces), BuildParams(kind="surface", max_level=6))


#: label -> pack() arguments, and the ADF_QUERY_PATHS / ADF_NORMAL_FORMATS the pack must get.
PACKS = {
    "grid, every leaf in the index grid": (dict(layout="grid"), PATH_GRID, 0),
    "grid + hash below level 4, float normals": (dict(layout="grid", grid_level=4, normals=True, normal_format="float"),
                                                 PATH_GRID | PATH_HASH, 2),
    "hash, rgb8 normals": (dict(layout="hash", normals=True), PATH_HASH, 1),
    "hash_opt, oct16 normals": (dict(layout="hash_opt", normals=True, normal_format="oct16"), PATH_HASH, 4),
    "brick": (dict(layout="brick"), PATH_BRICK16, 0),
    "brick, oct16 normals": (dict(layout="brick", normals=True), PATH_BRICK16, 4),
    "brick, 32-bit index grid": (dict(layout="brick", brick_grid_bits=32), PATH_BRICK, 0),
}


@pytest.fixture(scope="module")
def packs(adf):
    from adf_addon.gpu import pack

    return {label: pack(adf, **kwargs) for label, (kwargs, _, _) in PACKS.items()}


@pytest.mark.parametrize("label", list(PACKS))
def test_query_defines_name_exactly_the_packs_paths(packs, label):
    _, paths, normals = PACKS[label]
    uniforms = packs[label].uniforms
    assert query_paths(uniforms) == paths
    assert query_defines(uniforms) == {"ADF_QUERY_PATHS": str(paths), "ADF_NORMAL_FORMATS": str(normals),
                                       "ADF_SHEETS": "0"}


def test_sheet_leaves_get_their_path():
    """A pack with sheet leaves (``adf_sheet_split`` >= 0) compiles the sheet path too; others do not."""
    base = {"adf_brick_level": -1, "adf_grid_level": 6, "adf_max_level": 6, "adf_normal_mode": 0}
    assert query_defines(base)["ADF_SHEETS"] == "0"
    assert query_defines({**base, "adf_sheet_split": -1})["ADF_SHEETS"] == "0"
    assert query_defines({**base, "adf_sheet_split": 0}) == {"ADF_QUERY_PATHS": str(PATH_GRID),
                                                             "ADF_NORMAL_FORMATS": "0", "ADF_SHEETS": "1"}


def test_library_defaults_keep_every_path():
    iface = load_program("trace")
    assert iface.defines["ADF_QUERY_PATHS"] == str(PATH_GRID | PATH_HASH | PATH_BRICK | PATH_BRICK16)
    assert iface.defines["ADF_NORMAL_FORMATS"] == "7"


def test_with_defines_sets_a_variant():
    iface = load_program("trace")
    assert with_defines(iface, {"ADF_QUERY_PATHS": 4}).defines["ADF_QUERY_PATHS"] == "4"
    assert with_defines(iface, None) is iface
    with pytest.raises(ShaderInterfaceError, match="string or number"):
        with_defines(iface, {"ADF_QUERY_PATHS": [4]})


@pytest.mark.gl
def test_every_variant_compiles_with_moderngl(ctx):
    from adf_addon.gl.programs import build_program
    from adf_addon.shading.query_paths import every_variant

    for defines in every_variant():
        build_program(ctx, "trace", defines=defines).release()


def _assert_same_frames(fast, full, camera, modes, min_hits, label):
    """Both renderers draw bit-equal colour, statistics and hit points for each view mode and normal mode."""
    for mode in modes:
        for normals in ("gradient", "smooth"):
            s = TraceSettings(mode=mode, normals=normals)
            a, b = fast.render(camera, (64, 64), s), full.render(camera, (64, 64), s)
            assert a.hit_mask.sum() > min_hits, (label, mode)
            for field in ("color", "stats", "hit"):
                np.testing.assert_array_equal(getattr(a, field), getattr(b, field),
                                              err_msg=f"{label} {mode} {normals} {field}")


@pytest.mark.gl
@pytest.mark.parametrize("label", list(PACKS))
def test_specialised_tracer_draws_what_the_full_one_draws(ctx, adf, packs, label):
    """Bit for bit: colour, statistics (iterations, probes, depth, status) and hit points, every view mode,
    both normal modes, three cameras (one inside the box, so the near plane cuts the solid)."""
    from adf_addon.gl.renderer import TraceRenderer

    pk = packs[label]
    fast = TraceRenderer(adf, pack=pk)
    full = TraceRenderer(adf, pack=pk, specialise=False)
    try:
        assert fast.prog.iface.defines != full.prog.iface.defines
        lo, hi = adf.origin, adf.origin + adf.size
        inside = cam.Camera(cam.look_at(adf.origin + adf.size * np.array([0.5, 0.5, 0.55]),
                                        adf.origin + adf.size * np.array([0.9, 0.5, 0.5]), (0.0, 0.0, 1.0)),
                            cam.perspective(60.0, 1.0, 1e-3 * adf.size, 4.0 * adf.size))
        cameras = [cam.frame_bounds(lo, hi, "iso"), cam.frame_bounds(lo, hi, "top"), inside]
        for camera in cameras:
            _assert_same_frames(fast, full, camera, ("shaded", "iterations", "levels", "normals"), 100, label)
    finally:
        fast.release()
        full.release()


@pytest.mark.gl
@pytest.mark.parametrize("layout", ["grid", "brick"])
def test_sheet_leaves_draw_the_same_specialised(ctx, layout):
    """An ADF with sheet leaves (a tilted open disc): its program compiles the sheet path too, and draws what the
    program with every layout path draws (the sheet path on in both), both normal modes."""
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.gpu import pack
    from benchmarks.sheets import scenes

    disc = build(scenes.tilted_disc(), BuildParams(max_level=6))
    pk = pack(disc, layout=layout, normals=True)
    assert query_defines(pk.uniforms)["ADF_SHEETS"] == "1"
    fast = TraceRenderer(disc, pack=pk)
    full = TraceRenderer(disc, pack=pk, specialise=False)
    try:
        assert full.prog.iface.defines["ADF_SHEETS"] == "1"
        camera = cam.frame_bounds(disc.origin, disc.origin + disc.size, "iso")
        _assert_same_frames(fast, full, camera, ("shaded", "iterations", "normals"), 50, layout)
    finally:
        fast.release()
        full.release()


@pytest.mark.gl
def test_16_and_32_bit_brick_grids_draw_the_same(ctx, adf, packs):
    """The two forms of the brick index grid, each with its own compiled path, draw bit-equal frames."""
    from adf_addon.gl.renderer import TraceRenderer

    p16, p32 = packs["brick"], packs["brick, 32-bit index grid"]
    assert p16.textures["adf_grid"].dtype == np.uint16 and p32.textures["adf_grid"].dtype == np.float32
    r16, r32 = TraceRenderer(adf, pack=p16), TraceRenderer(adf, pack=p32)
    try:
        lo, hi = adf.origin, adf.origin + adf.size
        for view in ("iso", "top"):
            _assert_same_frames(r16, r32, cam.frame_bounds(lo, hi, view), ("shaded", "iterations", "levels"), 100,
                                f"16/32-bit grid {view}")
    finally:
        r16.release()
        r32.release()
