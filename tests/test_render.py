"""Headless sphere tracing against references: rasterised meshes, analytic spheres, extreme settings, CLI.

GL tests skip (with the reason) only when no EGL context can be created.
Measured on llvmpipe (2 cores) they take well under a minute together.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, build, gradient, storage
from adf_addon.core.sampling import leaf_level_at
from adf_addon.shading import camera as cam
from adf_addon.shading.palette import CAPPED_COLOR, LEVEL_COLORS
from adf_addon.shading.trace_settings import TraceSettings

pytestmark = pytest.mark.gl
# Not imported from conftest: a nested tests/*/conftest.py can shadow that module name.
ROOT = Path(__file__).resolve().parents[1]
SPOT = ROOT.parent / "shared" / "meshes" / "spot.obj"


def _mesh(name: str) -> Mesh:
    if name == "sphere":
        tm = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    elif name == "torus":
        tm = trimesh.creation.torus(major_radius=1.0, minor_radius=0.35)
    else:
        if not SPOT.is_file():
            pytest.fail(f"real test mesh missing: {SPOT} (CI and developers have ../shared/meshes)")
        return Mesh.from_file(SPOT)
    return Mesh.from_arrays(tm.vertices, tm.faces)


@pytest.fixture(scope="module")
def level8(ctx):
    """name → (mesh, level-8 surface ADF, TraceRenderer, MeshRasterizer)."""
    from adf_addon.gl.mesh_raster import MeshRasterizer
    from adf_addon.gl.renderer import TraceRenderer

    out = {}
    for name in ("sphere", "torus", "spot"):
        mesh = _mesh(name)
        adf = build(mesh, BuildParams(kind="surface", max_level=8))
        out[name] = (mesh, adf, TraceRenderer(adf), MeshRasterizer(mesh.vertices, mesh.faces, adf.origin, adf.size))
    return out


@pytest.fixture(scope="module")
def small(ctx):
    """A level-6 surface ADF of the unit sphere and its renderer (cheap extremes)."""
    from adf_addon.gl.renderer import TraceRenderer

    adf = build(_mesh("sphere"), BuildParams(kind="surface", max_level=6))
    return adf, TraceRenderer(adf)


def _finite(img) -> bool:
    return bool(np.all(np.isfinite(img.stats)) and np.all(np.isfinite(img.hit)))


# ------------------------------------------------------------------ against the rasterised mesh
@pytest.mark.parametrize("name", ["sphere", "torus", "spot"])
@pytest.mark.parametrize("view", ["iso", "front"])
def test_silhouette_and_depth_match_mesh_at_512(level8, name, view):
    """Geometry: IoU >= 0.99 with a cap high enough that no ray is cut short (the cap is tested below)."""
    from adf_addon.gl.metrics import depth_error, iou

    mesh, adf, tracer, raster = level8[name]
    camera = cam.frame_bounds(*mesh.bounds, view)
    img = tracer.render(camera, (512, 512), TraceSettings(max_iter=256))
    ref = raster.render(camera, (512, 512))
    assert _finite(img)
    assert iou(img.hit_mask, ref.mask) >= 0.99
    err = depth_error(img.hit, ref.hit, img.hit_mask & ref.mask, adf.size)
    # Reconstruction error of a level-8 surface ADF is below a finest cell almost everywhere.
    assert err["p99"] < 1.0 * adf.finest_cell, err
    # Alpha is exactly the hit mask: no ray drawn, alpha 0.
    assert np.array_equal(img.color[..., 3] > 0, img.hit_mask)


@pytest.mark.parametrize("name", ["torus", "spot"])
def test_default_cap_no_longer_cuts_grazing_rays(level8, name):
    """At the seed's cap of 64 the leaf-aware march finishes grazing rays too (the sphere march capped
    0.7-2.6% of the hit pixels here, seed Fig. 4.2/4.3): the image is the one of cap 256."""
    from adf_addon.gl.metrics import iou, trace_metrics

    mesh, adf, tracer, raster = level8[name]
    camera = cam.frame_bounds(*mesh.bounds, "top")
    img = tracer.render(camera, (512, 512), TraceSettings())
    deep = tracer.render(camera, (512, 512), TraceSettings(max_iter=256))
    ref = raster.render(camera, (512, 512))
    m = trace_metrics(img.stats)
    assert m["capped_pixels"] <= 0.0005 * m["hit_pixels"], m
    assert m["max_iterations"] < 64 and m["mean_iterations"] < 6.0, m
    assert iou(img.hit_mask, deep.hit_mask) >= 0.9995
    assert iou(img.hit_mask, ref.mask) >= 0.99


@pytest.fixture(scope="module")
def sphere_march(level8):
    """name → the sphere march the project traced with before issue 15, on the same pack as ``level8``'s tracer."""
    from adf_addon.gl.renderer import TraceRenderer
    from benchmarks.render import tracers

    return {name: TraceRenderer(adf, pack=tracer.pack, search_path=tracers.search_path("sphere"))
            for name, (_, adf, tracer, _) in level8.items()}


@pytest.mark.parametrize("name", ["sphere", "torus", "spot"])
@pytest.mark.parametrize("view", ["iso", "front"])
def test_leaf_tracer_draws_the_sphere_march_image_in_fewer_steps(level8, sphere_march, name, view):
    """Issue 15: the surface does not change (the sphere march's hits once it no longer caps, every hit within
    about eps of the iso-surface), in well under the sphere march's steps and with no ray capped at 64."""
    from adf_addon.gl.metrics import trace_metrics
    from benchmarks.render.measure import compare_images

    mesh, adf, tracer, _ = level8[name]
    camera = cam.frame_bounds(*mesh.bounds, view)
    img = tracer.render(camera, (384, 384), TraceSettings())
    old64 = sphere_march[name].render(camera, (384, 384), TraceSettings())
    old = sphere_march[name].render(camera, (384, 384), TraceSettings(max_iter=1024))
    eps = TraceSettings().eps_mesh(adf)
    cmp = compare_images(img, old, adf, eps)
    assert cmp["iou"] >= 0.999, cmp
    # Hits are where the field reaches c + eps; the few above are crack walls, drawn at a face where the field
    # jumps (up to 0.24 finest cells = 4.8 eps near the surface in the cracks study).
    assert cmp["field_p99_eps"] <= 1.05 and cmp["field_max_eps"] <= 10.0, cmp
    assert cmp["depth_p99_eps"] <= 3.0, cmp
    m, m_old = trace_metrics(img.stats), trace_metrics(old64.stats)
    assert m["capped_pixels"] == 0 and m["mean_iterations"] <= 0.6 * m_old["mean_iterations"], (m, m_old)
    assert m["mean_iterations_silhouette"] < m_old["mean_iterations_silhouette"]


def test_oblique_camera_spot(level8, sphere_march):
    """Issue 15's oblique camera (there on the bunny): fewer steps, grazing rays no longer capped, the
    silhouette no worse against the rasterised mesh."""
    from adf_addon.gl.metrics import iou, trace_metrics
    from benchmarks.render.measure import oblique_camera

    mesh, adf, tracer, raster = level8["spot"]
    camera = oblique_camera(*mesh.bounds)
    img = tracer.render(camera, (512, 512), TraceSettings())
    old = sphere_march["spot"].render(camera, (512, 512), TraceSettings())
    ref = raster.render(camera, (512, 512))
    m, m_old = trace_metrics(img.stats), trace_metrics(old.stats)
    assert m["mean_iterations"] <= 8.0 and m["capped_pixels"] <= 150, m
    assert m_old["capped_pixels"] > m["capped_pixels"]
    assert iou(img.hit_mask, ref.mask) >= iou(old.hit_mask, ref.mask)


def test_depth_target_matches_hit_projection(level8):
    mesh, adf, tracer, _ = level8["torus"]
    camera = cam.frame_bounds(*mesh.bounds, "iso")
    img = tracer.render(camera, (128, 128))
    u = img.hit[img.hit_mask][:, :3].astype(np.float64)
    clip = np.c_[u, np.ones(len(u))] @ cam.u_to_clip(camera, adf.origin, adf.size).T
    window_z = 0.5 * clip[:, 2] / clip[:, 3] + 0.5
    assert np.allclose(img.stats[img.hit_mask][:, 2], window_z, atol=2e-6)


# ------------------------------------------------------------------ iso-values and projections
@pytest.mark.parametrize("ortho", [False, True])
def test_iso_offset_sphere_matches_analytic_silhouette(ctx, ortho):
    from adf_addon.gl.metrics import iou
    from adf_addon.gl.renderer import TraceRenderer

    # Global ADF (bounded error everywhere) with room in the box for the offset surface r + c = 1.5.
    adf = build(_mesh("sphere"), BuildParams(kind="global", max_level=6, error=2e-3, padding=0.4))
    tracer = TraceRenderer(adf)
    camera = cam.frame_box(adf.origin, adf.size, "iso", ortho=ortho)
    for c, radius in ((0.5, 1.5), (-0.5, 0.5)):
        img = tracer.render(camera, (256, 256), TraceSettings(iso=c, max_iter=256))
        assert iou(img.hit_mask, cam.sphere_mask(camera, (256, 256), np.zeros(3), radius)) >= 0.99
        hit = adf.origin + adf.size * img.hit[img.hit_mask][:, :3].astype(np.float64)
        assert np.abs(np.linalg.norm(hit, axis=1) - radius).max() < 0.01


def test_perspective_and_camera_json_agree(small, tmp_path):
    adf, tracer = small
    framed = cam.frame_box(adf.origin, adf.size, "right")
    again = cam.Camera.from_json(json.dumps(framed.to_dict()))
    a = tracer.render(framed, (96, 96))
    b = tracer.render(again, (96, 96))
    assert np.array_equal(a.color, b.color)


def test_mirrored_camera_still_draws(small):
    """A camera with negative determinant flips the screen winding; culling must follow."""
    adf, tracer = small
    c = cam.frame_box(adf.origin, adf.size, "iso")
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    flipped = cam.Camera(c.view, mirror @ c.projection)
    a, b = tracer.render(c, (96, 96)), tracer.render(flipped, (96, 96))
    assert np.array_equal(a.hit_mask, b.hit_mask[:, ::-1])


# ------------------------------------------------------------------ views
def test_view_modes(small):
    adf, tracer = small
    camera = cam.frame_box(adf.origin, adf.size, "front")
    shaded = tracer.render(camera, (128, 128), TraceSettings(mode="shaded"))
    assert shaded.hit_mask.sum() > 1000

    levels = tracer.render(camera, (128, 128), TraceSettings(mode="levels"))
    mask = levels.hit_mask
    u = levels.hit[mask][:, :3].astype(np.float64)
    cpu_level = leaf_level_at(adf, adf.origin + adf.size * u)
    assert np.mean(np.rint(levels.hit[mask][:, 3]) == cpu_level) > 0.99
    # Colour hue follows the palette: the brightest channel of the pixel is the palette's brightest.
    rgb = levels.color[mask][:, :3].astype(float)
    pal = LEVEL_COLORS[np.rint(levels.hit[mask][:, 3]).astype(int)]
    assert np.mean(np.argmax(rgb, 1) == np.argmax(pal, 1)) > 0.9

    normals = tracer.render(camera, (128, 128), TraceSettings(mode="normals"))
    g = gradient(adf, adf.origin + adf.size * normals.hit[normals.hit_mask][:, :3].astype(np.float64))
    g /= np.linalg.norm(g, axis=1, keepdims=True)
    assert np.abs(normals.color[normals.hit_mask][:, :3] / 255.0 - (g * 0.5 + 0.5)).max() < 0.02

    smooth = tracer.render(camera, (128, 128), TraceSettings(mode="normals", normals="smooth"))
    assert np.array_equal(smooth.hit_mask, normals.hit_mask)


def test_iterations_view_marks_capped_rays_red(small):
    adf, tracer = small
    camera = cam.frame_box(adf.origin, adf.size, "front")
    img = tracer.render(camera, (128, 128), TraceSettings(mode="iterations", max_iter=6))
    capped = img.status == 3
    assert capped.any() and img.hit_mask.any()
    assert np.all(img.color[capped][:, :3] == (CAPPED_COLOR * 255).astype(np.uint8))
    assert np.all(img.color[capped][:, 3] == 255)
    # Hits ramp from light green (1 iteration) towards dark blue (cap): more iterations, darker.
    hit_it = img.stats[img.hit_mask][:, 0]
    brightness = img.color[img.hit_mask][:, :3].astype(float).sum(1)
    assert np.corrcoef(hit_it, brightness)[0, 1] < -0.9
    shaded = tracer.render(camera, (128, 128), TraceSettings(mode="shaded", max_iter=6))
    assert np.all(shaded.color[shaded.status == 3][:, 3] == 0)  # capped rays are not drawn when shading


def test_smooth_normals_render(small):
    from adf_addon.gl.renderer import TraceRenderer

    adf, _ = small
    tracer = TraceRenderer(adf, normals="smooth")
    img = tracer.render(cam.frame_box(adf.origin, adf.size, "iso"), (96, 96), TraceSettings(normals="smooth"))
    assert img.hit_mask.sum() > 500 and _finite(img)


def test_octree_wire_uses_level_palette(small):
    from adf_addon.gl.wire import WireRenderer
    from adf_addon.shading.wire_geometry import octree_edges

    adf, _ = small
    positions, levels = octree_edges(adf)
    assert len(positions) == len(levels) and len(positions) % 2 == 0
    assert positions.min() >= 0 and positions.max() <= 1
    wire = WireRenderer(adf)
    image = wire.render(cam.frame_box(adf.origin, adf.size, "iso"), (128, 128))
    drawn = image[image[..., 3] > 0][:, :3].astype(int)
    palette = np.rint(LEVEL_COLORS[np.unique(adf.leaf_level)] * 255).astype(int)
    assert len(drawn) > 500
    assert np.all(np.abs(drawn[:, None, :] - palette[None]).max(-1).min(1) <= 1)


# ------------------------------------------------------------------ extremes
@pytest.mark.parametrize("eps", [1e-12, 1e3])
def test_extreme_eps(small, eps):
    from adf_addon.gl.metrics import trace_metrics

    adf, tracer = small
    img = tracer.render(cam.frame_box(adf.origin, adf.size, "iso"), (96, 96), TraceSettings(eps=eps))
    m = trace_metrics(img.stats)
    assert _finite(img) and m["hit_pixels"] > 0
    if eps > adf.size:  # every ray is within eps at the box face: the whole box is "surface"
        assert m["hit_pixels"] == m["traced_pixels"] and m["max_iterations"] == 1


def test_cap_of_one(small):
    from adf_addon.gl.metrics import trace_metrics

    adf, tracer = small
    img = tracer.render(cam.frame_box(adf.origin, adf.size, "iso"), (96, 96), TraceSettings(max_iter=1))
    m = trace_metrics(img.stats)
    assert _finite(img) and m["max_iterations"] == 1 and m["capped_pixels"] > 0


def test_grazing_view_of_a_slab(ctx):
    """Rays nearly parallel to a large flat face: many iterations, capped not hung, no NaN."""
    from adf_addon.gl.metrics import trace_metrics
    from adf_addon.gl.renderer import TraceRenderer

    box = trimesh.creation.box(extents=(2.0, 2.0, 0.1))
    adf = build(Mesh.from_arrays(box.vertices, box.faces), BuildParams(kind="surface", max_level=6))
    tracer = TraceRenderer(adf)
    eye = np.array([3.0, 0.0, 0.06])  # 0.01 above the top face, looking across it
    camera = cam.Camera(cam.look_at(eye, (0.0, 0.0, 0.05), (0, 0, 1)), cam.perspective(30, 1.0, 0.01, 10.0))
    img = tracer.render(camera, (96, 96), TraceSettings(max_iter=64))
    m = trace_metrics(img.stats)
    assert _finite(img) and m["hit_pixels"] > 0 and m["max_iterations"] <= 64


def test_camera_inside_box_outside_surface(small):
    from adf_addon.gl.metrics import iou

    adf, tracer = small
    eye = np.array([1.05, 0.0, 0.0])  # the box reaches |x| = 1.1, the sphere 1.0
    camera = cam.Camera(cam.look_at(eye, (0.0, 0.0, 0.0), (0, 0, 1)), cam.perspective(90, 1.0, 0.01, 10.0))
    assert cam.proxy_mode(camera, adf.origin, adf.size) == "back"
    img = tracer.render(camera, (96, 96))
    assert _finite(img)
    assert iou(img.hit_mask, cam.sphere_mask(camera, (96, 96), np.zeros(3), 1.0)) > 0.97


def test_camera_inside_the_surface_is_an_immediate_hit(small):
    adf, tracer = small
    camera = cam.Camera(cam.look_at((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0, 0, 1)), cam.perspective(60, 1.0, 0.01, 5.0))
    img = tracer.render(camera, (64, 64))
    assert _finite(img) and img.hit_mask.all()
    assert np.all(img.stats[..., 0] == 1)
    assert img.stats[..., 2].max() < 1e-3  # depth at the near plane


def test_camera_beyond_near_and_far_uses_screen_proxy(small):
    adf, tracer = small
    camera = cam.Camera(cam.look_at((1.05, 0.0, 0.0), (0.0, 0.0, 0.0), (0, 0, 1)), cam.perspective(60, 1.0, 0.01, 0.5))
    img = tracer.render(camera, (64, 64))
    assert tracer.last_proxy == "screen" and _finite(img)
    # Nothing beyond the far plane is drawn: the sphere is 0.05 ahead, its back 2.05.
    assert img.hit_mask.any() and np.all(img.stats[img.hit_mask][:, 2] <= 1.0)


def test_over_relaxation_matches_plain_tracing(level8):
    from adf_addon.gl.metrics import iou

    mesh, adf, tracer, _ = level8["torus"]
    camera = cam.frame_bounds(*mesh.bounds, "iso")
    plain = tracer.render(camera, (256, 256), TraceSettings(max_iter=256))
    relaxed = tracer.render(camera, (256, 256), TraceSettings(max_iter=256, relax=True, omega=1.6))
    assert iou(plain.hit_mask, relaxed.hit_mask) > 0.995 and _finite(relaxed)


# ------------------------------------------------------------------ errors and the CLI
def test_shader_compile_error_names_the_body(ctx, tmp_path):
    from adf_addon.gl.programs import ShaderCompileError, build_program

    (tmp_path / "bad.program.json").write_text(json.dumps({
        "vertex": ["bad.vert.glsl"], "fragment": ["bad.frag.glsl"], "vertex_inputs": [{"name": "pos", "type": "vec3"}],
        "fragment_outputs": [{"name": "frag_color", "type": "vec4"}]}))
    (tmp_path / "bad.vert.glsl").write_text("void main() { gl_Position = vec4(pos, 1.0); }\n")
    (tmp_path / "bad.frag.glsl").write_text("void main()\n{\n  frag_color = not_declared;\n}\n")
    with pytest.raises(ShaderCompileError, match="bad.frag.glsl:3"):
        build_program(ctx, "bad", [tmp_path])


@pytest.fixture(scope="module")
def saved_adf(tmp_path_factory, small):
    path = tmp_path_factory.mktemp("render") / "sphere.npz"
    storage.save(small[0], path)
    return path


def _cli(*args):
    from adf_addon.cli.main import main

    return main([str(a) for a in args])


def test_cli_render_json_and_reference(saved_adf, tmp_path, capsys):
    from PIL import Image

    ref = tmp_path / "sphere.obj"
    trimesh.creation.icosphere(subdivisions=4, radius=1.0).export(ref)
    out = tmp_path / "r.png"
    assert _cli("render", saved_adf, "-o", out, "--size", 96, 64, "--mode", "iterations", "--reference", ref,
                "--repeat", 2, "--json") == 0
    stats = json.loads(capsys.readouterr().out)
    for key in ("mean_iterations", "max_iterations", "hit_pixels", "capped_pixels", "frame_seconds", "mean_probes"):
        assert key in stats, key
    assert stats["reference"]["silhouette_iou"] > 0.97 and stats["frame_seconds"] > 0
    image = np.asarray(Image.open(out))
    assert image.shape == (64, 192, 4)  # ADF | mesh, side by side
    assert image[..., 3].min() == 0 and image[..., 3].max() == 255


@pytest.mark.parametrize("view", ["top", "back"])
def test_cli_render_views_ortho_and_wire(saved_adf, tmp_path, capsys, view):
    assert _cli("render", saved_adf, "-o", tmp_path / "a.png", "--size", 48, 48, "--view", view, "--ortho",
                "--normals", "smooth", "--mode", "normals") == 0
    assert _cli("render", saved_adf, "-o", tmp_path / "w.png", "--size", 48, 48, "--mode", "wire", "--json") == 0
    assert "wire_vertices" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args, message",
    [
        (["missing.npz", "-o", "{tmp}/a.png"], "not found"),
        (["{adf}", "-o", "{tmp}/a.png", "--size", "0", "10"], "size"),
        (["{adf}", "-o", "{tmp}/nowhere/a.png"], "folder"),
        (["{adf}", "-o", "{tmp}/a.png", "--camera", "{{bad json"], "camera"),
        (["{adf}", "-o", "{tmp}/a.png", "--max-iter", "0"], "max_iter"),
        (["{adf}", "-o", "{tmp}/a.png", "--eps", "-1"], "eps"),
        (["{adf}", "-o", "{tmp}/a.png", "--reference", "{tmp}/none.obj"], "not found"),
        (["{adf}", "-o", "{tmp}/a.jpg"], ".png"),
    ],
)
def test_cli_render_errors_are_one_line(saved_adf, tmp_path, capsys, args, message):
    argv = [a.format(adf=saved_adf, tmp=tmp_path) for a in args]
    assert _cli("render", *argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "\n" not in err and message in err


@pytest.mark.blender
@pytest.mark.skipif(importlib.util.find_spec("bpy") is None, reason="bpy is not installed")
def test_blender_draws_the_recipe_like_moderngl(saved_adf, small, tmp_path):
    """Blender's gpu module, fed from the recipe (UBO bytes, push constants, pack textures), draws the same frame."""
    out = tmp_path / "blender.npy"
    argv = [sys.executable, "-m", "adf_addon.shading.blender_trace", str(saved_adf), "96", "64", str(out)]
    proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    blender = np.load(out)
    adf, tracer = small
    ours = tracer.render(cam.frame_box(adf.origin, adf.size, "iso", aspect=96 / 64), (96, 64))
    assert np.array_equal(blender[..., 3] > 0, ours.hit_mask) and ours.hit_mask.sum() > 300
    assert np.abs(blender[..., :3] - ours.color[..., :3] / 255.0).max() < 2.5 / 255
