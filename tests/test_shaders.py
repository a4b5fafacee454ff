"""Shader interface system: program JSON validation, body scanning, preludes, Blender recipes.

Everything here is pure Python except the last test, which compiles every
program with Blender's ``gpu`` module in a subprocess (bpy is heavy and must
not load into the pytest process).
"""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from adf_addon.shading import blender_info, glsl_prelude, palette
from adf_addon.shading import camera as cam
from adf_addon.shading.errors import ParameterError, ShaderInterfaceError
from adf_addon.shading.glsl_scan import scan_body
from adf_addon.shading.interface import SHADER_DIR, list_programs, load_program
from adf_addon.shading.trace_settings import TraceSettings
from adf_addon.shading.ubo import pack_block

PROGRAMS = ("trace", "octree_wire", "mesh", "gpu_sample")
ROOT = Path(__file__).resolve().parents[1]  # not from conftest: a nested conftest.py can shadow that module


# ------------------------------------------------------------------ the shipped programs
def test_every_program_loads_and_fits_push_constant_budget():
    assert set(PROGRAMS) <= set(list_programs())
    for name in list_programs():
        iface = load_program(name)
        assert iface.push_constant_bytes <= 128, name
        assert iface.fragment_outputs


def test_no_body_in_shaders_declares_interface():
    bodies = sorted(SHADER_DIR.rglob("*.glsl"))
    assert any(p.name == "adf_query.glsl" for p in bodies), "the query library is part of the scan"
    for path in bodies:
        assert scan_body(path.read_text(), path.name) == [], path


def test_trace_interface_merges_library_first():
    iface = load_program("trace")
    lib = json.loads((SHADER_DIR / "lib" / "adf_query.interface.json").read_text())
    lib_samplers = [s["name"] for s in lib["samplers"]]
    assert [s.name for s in iface.samplers[: len(lib_samplers)]] == lib_samplers
    assert [s.slot for s in iface.samplers] == list(range(len(iface.samplers)))
    names = {u.name for u in iface.uniforms}
    assert {u["name"] for u in lib["uniforms"]} <= names and "u_to_clip" not in names  # it is a block member
    block = iface.block("TraceParams")
    assert block.size % 16 == 0 and block.size == 224
    assert iface.depth_write == "any"


# ------------------------------------------------------------------ body scanner
@pytest.mark.parametrize(
    "body",
    [
        "#version 330 core\nvoid main() {}",
        "uniform float x;\nvoid main() {}",
        "layout(location = 0) out vec4 c;\nvoid main() {}",
        "in vec3 p;\nvoid main() {}",
        "flat out int k;\nvoid main() {}",
        "#extension GL_ARB_foo : enable\nvoid main() {}",
    ],
)
def test_scanner_rejects_declarations(body):
    assert scan_body(body)


def test_scanner_allows_parameter_qualifiers_and_comments():
    body = """
    // uniform float commented_out;
    /* in vec3 also_commented; */
    float f(in vec3 a, out float b, inout int c) { b = a.x; c += 1; return b; }
    #define USES_IN_IN_A_MACRO(in) in
    void main() { float b; int c = 0; f(vec3(1.0), b, c); }
    """
    assert scan_body(body) == []


# ------------------------------------------------------------------ validation errors
def _program(tmp_path, doc: dict, bodies: dict | None = None):
    bodies = bodies or {"v.glsl": "void main() { gl_Position = vec4(0.0); }",
                        "f.glsl": "void main() { frag_color = vec4(1.0); }"}
    for name, text in bodies.items():
        (tmp_path / name).write_text(text)
    base = {"vertex": ["v.glsl"], "fragment": ["f.glsl"], "fragment_outputs": [{"name": "frag_color", "type": "vec4"}]}
    (tmp_path / "p.program.json").write_text(json.dumps({**base, **doc}))
    return lambda: load_program("p", [tmp_path])


@pytest.mark.parametrize(
    "doc, message",
    [
        ({"uniforms": [{"name": f"m{i}", "type": "mat4"} for i in range(3)]}, "128"),
        ({"uniform_blocks": [{"type": "B", "name": "b", "members": [{"name": "v", "type": "vec3"}]}]}, "vec3"),
        ({"uniform_blocks": [{"type": "B", "name": "b",
                              "members": [{"name": "a", "type": "float"}, {"name": "v", "type": "vec4"}]}]}, "padding"),
        ({"uniform_blocks": [{"type": "B", "name": "b", "members": [{"name": "a", "type": "float"}]}]},
         "multiple of 16"),
        ({"uniforms": [{"name": "x", "type": "float"}], "samplers": [{"name": "x", "type": "FLOAT_2D"}]}, "clashes"),
        ({"varyings": [{"name": "k", "type": "int", "interpolation": "smooth"}]}, "flat"),
        ({"samplers": [{"name": "s", "type": "FLOAT_7D"}]}, "not supported"),
        ({"uniforms": [{"name": "gl_Thing", "type": "float"}]}, "reserved"),
        ({"colour": 1}, "unknown keys"),
        ({"vertex": ["missing.glsl"]}, "not found"),
        ({"depth_write": "sometimes"}, "depth_write"),
        ({"includes": ["../escape.json"]}, "relative path"),
    ],
)
def test_invalid_programs_are_rejected(tmp_path, doc, message):
    with pytest.raises(ShaderInterfaceError, match=message):
        _program(tmp_path, doc)()


def test_body_declaring_uniform_is_rejected(tmp_path):
    load = _program(tmp_path, {}, {"v.glsl": "uniform mat4 m;\nvoid main() { gl_Position = vec4(0.0); }",
                                   "f.glsl": "void main() { frag_color = vec4(1.0); }"})
    with pytest.raises(ShaderInterfaceError, match="v.glsl:1"):
        load()


def test_stage_without_main_is_rejected(tmp_path):
    load = _program(tmp_path, {}, {"v.glsl": "void helper() {}", "f.glsl": "void main() { frag_color = vec4(1.0); }"})
    with pytest.raises(ShaderInterfaceError, match="main"):
        load()


def test_search_path_overrides_library(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "adf_query.interface.json").write_text(json.dumps(
        {"samplers": [{"name": "stand_in", "type": "FLOAT_3D"}], "uniforms": [{"name": "adf_size", "type": "float"}]}))
    iface = load_program("trace", [tmp_path, SHADER_DIR])
    assert iface.samplers[0].name == "stand_in"


# ------------------------------------------------------------------ prelude and recipe
def test_moderngl_prelude_declares_the_interface():
    iface = load_program("trace")
    vert = glsl_prelude.stage_source(iface, "vertex").text
    frag = glsl_prelude.stage_source(iface, "fragment").text
    assert vert.startswith("#version 330 core\n") and frag.startswith("#version 330 core\n")
    assert "layout(location = 0) in vec3 pos;" in vert and "in vec3 pos" not in frag
    assert "layout(location = 1) out vec4 frag_stats;" in frag
    assert "struct TraceParams {" in frag and "uniform _params_block { TraceParams params; };" in frag
    assert "uniform sampler2D adf_hash;" in frag and "uniform sampler3D adf_grid;" in frag
    v430 = glsl_prelude.prelude(iface, "fragment", 430)
    assert "layout(std140, binding = 0) uniform" in v430 and "layout(binding = 0) uniform sampler2D adf_hash;" in v430


def test_explain_log_names_body_files():
    src = glsl_prelude.stage_source(load_program("trace"), "fragment")
    names = [p.name for p in src.bodies]
    start = src.starts[names.index("trace.frag.glsl")]
    lines = src.text.splitlines()
    body = (SHADER_DIR / "trace.frag.glsl").read_text().splitlines()
    assert lines[start - 1: start - 1 + len(body)] == body
    assert glsl_prelude.explain_log(f"0:{start + 11}(3): error: x", src).startswith("trace.frag.glsl:12(")
    assert glsl_prelude.explain_log(f"0({start + 11}) : error C0000", src).startswith("trace.frag.glsl:12 ")
    assert glsl_prelude.explain_log("0:3(1): error: y", src).startswith("<fragment prelude>:3")


def test_blender_recipe_of_trace():
    rec = blender_info.recipe(load_program("trace"))
    calls = rec.calls
    # u_to_clip is in the block: the query library's push constants alone (56 B of scalars, then the
    # 16-bit grid's two ivec4 coarse ends at 16-byte alignment) stay below Blender's 128 bytes.
    assert not any(c[0] == "push_constant" and c[-1] == "u_to_clip" for c in calls) and rec.push_constant_bytes == 96
    assert ("sampler", 0, "FLOAT_2D", "adf_hash") in calls and ("sampler", 3, "FLOAT_3D", "adf_grid") in calls
    assert ("uniform_buf", 0, "TraceParams", "params") in calls
    assert ("vertex_in", 0, "VEC3", "pos") in calls
    assert ("fragment_out", 0, "VEC4", "frag_color") in calls and ("fragment_out", 2, "VEC4", "frag_hit") in calls
    assert ("depth_write", "ANY") in calls
    assert "struct TraceParams" in rec.typedef_source and rec.push_constant_bytes <= 128
    sources = {c[0]: c[1] for c in calls if c[0].endswith("_source") and c[0] != "typedef_source"}
    assert "#version" not in sources["fragment_source"] and "void main()" in sources["fragment_source"]
    wire = blender_info.recipe(load_program("octree_wire"))
    assert wire.interfaces == {"octree_wire_iface": [("flat", "FLOAT", "v_level")]}
    assert ("vertex_out", "octree_wire_iface") in wire.calls


def test_ubo_packing_is_column_major_std140():
    block = load_program("trace").block("params")
    m = np.arange(16, dtype=np.float64).reshape(4, 4)
    values = {mem.name: 0 for mem in block.members}
    values.update(clip_to_u=m, viewport=(1, 2, 3, 4), iso=0.5, max_iter=64)
    values.update(u_to_clip=2 * m, box_lo=(0.1, 0.2, 0.3, 0.0), box_hi=(0.7, 0.8, 0.9, 0.0))
    data = pack_block(block, values)
    assert len(data) == 224
    floats = np.frombuffer(data, dtype=np.float32)
    assert np.array_equal(floats[:16].reshape(4, 4), m.T)  # first column = first 4 floats
    assert floats[16:20].tolist() == [1, 2, 3, 4] and floats[20] == 0.5
    assert np.frombuffer(data, dtype=np.int32)[22] == 64
    assert np.array_equal(floats[32:48].reshape(4, 4), 2 * m.T)  # u_to_clip, after the scalars
    assert np.allclose(floats[48:56], [0.1, 0.2, 0.3, 0.0, 0.7, 0.8, 0.9, 0.0])  # the trace box, last
    with pytest.raises(ParameterError, match="no value"):
        pack_block(block, {"iso": 1.0})


def test_palette_matches_glsl():
    text = (SHADER_DIR / "lib" / "palette.glsl").read_text()
    table = [tuple(map(float, m)) for m in re.findall(r"return vec3\(([\d.]+), ([\d.]+), ([\d.]+)\);", text)]
    assert np.allclose(np.array(table[: len(palette.LEVEL_COLORS)]), palette.LEVEL_COLORS)
    for name in ("CAPPED", "ITER_FIRST", "ITER_LAST"):
        values = re.search(rf"PALETTE_{name} = vec3\(([\d.]+), ([\d.]+), ([\d.]+)\)", text).groups()
        expected = getattr(palette, f"{name}_COLOR" if name == "CAPPED" else name)
        assert np.allclose(np.array(values, dtype=float), expected)


# ------------------------------------------------------------------ settings and cameras
@pytest.mark.parametrize(
    "kwargs",
    [{"mode": "xray"}, {"normals": "flat"}, {"eps": -1.0}, {"eps": float("nan")}, {"max_iter": 0},
     {"max_iter": 10**6}, {"safety": 0.0}, {"safety": 1.5}, {"omega": 2.0}, {"iso": float("inf")}],
)
def test_trace_settings_reject_bad_values(kwargs):
    with pytest.raises(ParameterError):
        TraceSettings(**kwargs)


def test_step_scale_defaults_by_kind():
    assert TraceSettings().step_scale("surface") == 0.9
    assert TraceSettings().step_scale("global") == 1.0 == TraceSettings().step_scale("boundary")
    assert TraceSettings(safety=0.5).step_scale("global") == 0.5


@pytest.mark.parametrize("view", cam.VIEWS)
@pytest.mark.parametrize("ortho", [False, True])
def test_framed_box_is_inside_the_frustum(view, ortho):
    origin, size = np.array([10.0, -3.0, 2.0]), 4.0
    c = cam.frame_box(origin, size, view, aspect=1.5, ortho=ortho)
    corners = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1, 1] for i in range(8)], dtype=float)
    clip = corners @ cam.u_to_clip(c, origin, size).T
    ndc = clip[:, :3] / clip[:, 3:]
    assert np.all(np.abs(ndc) <= 1.0) and c.is_perspective == (not ortho)
    assert cam.proxy_mode(c, origin, size) == "front"


def test_proxy_mode_inside_the_box():
    origin, size = np.zeros(3), 1.0
    inside = cam.Camera(cam.look_at((0.5, 0.5, 0.5), (1, 0.5, 0.5), (0, 0, 1)), cam.perspective(60, 1, 0.01, 10))
    assert cam.proxy_mode(inside, origin, size) == "back"
    short = cam.Camera(inside.view, cam.perspective(60, 1, 0.01, 0.2))
    assert cam.proxy_mode(short, origin, size) == "screen"


def test_far_origin_keeps_u_space_precision():
    size = 2.0
    near_origin, far_origin = np.zeros(3), np.full(3, 1e6)
    a = cam.frame_box(near_origin, size, "iso")
    shift = np.eye(4)
    shift[:3, 3] = -far_origin  # the same camera moved with the ADF
    b = cam.Camera(a.view @ shift, a.projection)
    ua = cam.u_to_clip(a, near_origin, size).astype(np.float32)
    ub = cam.u_to_clip(b, far_origin, size).astype(np.float32)
    assert np.allclose(ua, ub, rtol=0, atol=1e-6 * np.abs(ua).max())


def test_camera_json_errors(tmp_path):
    with pytest.raises(ParameterError, match="not found"):
        cam.Camera.from_json(str(tmp_path / "nope.json"))
    with pytest.raises(ParameterError, match="4x4"):
        cam.Camera.from_json('{"view": [[1, 0], [0, 1]], "projection": [[1, 0], [0, 1]]}')
    with pytest.raises(ParameterError, match="singular"):
        cam.Camera.from_json(json.dumps({"view": np.zeros((4, 4)).tolist(), "projection": np.eye(4).tolist()}))
    c = cam.frame_box(np.zeros(3), 1.0, "front")
    again = cam.Camera.from_json(json.dumps(c.to_dict()))
    assert np.allclose(again.view, c.view) and np.allclose(again.projection, c.projection)


def test_png_writer_roundtrip(tmp_path):
    from PIL import Image

    from adf_addon.shading.png import write_png

    rgba = np.random.default_rng(0).integers(0, 256, (5, 7, 4), dtype=np.uint8)
    write_png(str(tmp_path / "x.png"), rgba)
    assert np.array_equal(np.asarray(Image.open(tmp_path / "x.png")), rgba)


# ------------------------------------------------------------------ Blender
@pytest.mark.blender
@pytest.mark.skipif(importlib.util.find_spec("bpy") is None, reason="bpy is not installed")
def test_every_program_compiles_in_blender():
    """Blender's own GLSL front end accepts every recipe (renders one 8x8 Workbench frame first)."""
    proc = subprocess.run([sys.executable, "-m", "adf_addon.shading.blender_info"], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("{")]
    assert lines, proc.stdout[-2000:] + proc.stderr[-2000:]
    outcome = json.loads(lines[-1])
    assert set(PROGRAMS) <= set(outcome)
    assert sum(k.startswith("trace[") for k in outcome) >= 14  # every query-path variant (shading.query_paths)
    assert all(v == "ok" for v in outcome.values()), outcome
    assert proc.returncode == 0
