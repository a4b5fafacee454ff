"""Rendering and GPU lookup at the extremes (stability issue): each case states its expectation.

docs/limits.md lists them with what was measured.
"""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, ParameterError, build, sample
from adf_addon.core.sampling import locate
from adf_addon.shading import camera as cam
from adf_addon.shading.trace_settings import TraceSettings

pytestmark = pytest.mark.gl
SIZE = (96, 96)


def _sphere_adf(offset=(0.0, 0.0, 0.0), level=6):
    tm = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    return build(
        Mesh.from_arrays(tm.vertices + np.asarray(offset), tm.faces), BuildParams(kind="surface", max_level=level)
    )


@pytest.fixture(scope="module")
def sphere(ctx):
    from adf_addon.gl.renderer import TraceRenderer

    adf = _sphere_adf()
    return adf, TraceRenderer(adf)


def _metrics(img):
    from adf_addon.gl.metrics import trace_metrics

    assert np.all(np.isfinite(img.stats)) and np.all(np.isfinite(img.hit)), "NaN or inf in the render"
    return trace_metrics(img.stats)


def test_iso_below_the_field_draws_nothing_and_stops(sphere):
    """Expectation: c below every value of the field (deeper than the centre): no hit, every ray ends by the cap."""
    adf, tracer = sphere
    img = tracer.render(cam.frame_box(adf.origin, adf.size, "iso"), SIZE, TraceSettings(iso=-10.0, max_iter=64))
    m = _metrics(img)
    assert m["hit_pixels"] == 0 and m["max_iterations"] <= 64


def test_iso_above_the_field_is_the_box(sphere):
    """Expectation: c above every value: every point is inside the offset surface, so each ray hits at box entry."""
    adf, tracer = sphere
    img = tracer.render(cam.frame_box(adf.origin, adf.size, "iso"), SIZE, TraceSettings(iso=10.0 * adf.size))
    m = _metrics(img)
    assert m["hit_pixels"] == m["traced_pixels"] > 0 and m["max_iterations"] == 1


def test_eps_zero_is_raised_to_the_float32_floor(sphere):
    """Expectation: ε = 0 renders like the tiniest ε (raised to 4e-7 of the box), capped, not hung."""
    from adf_addon.gl.metrics import iou

    adf, tracer = sphere
    camera = cam.frame_box(adf.origin, adf.size, "front")
    zero = tracer.render(camera, SIZE, TraceSettings(eps=0.0, max_iter=256))
    tiny = tracer.render(camera, SIZE, TraceSettings(eps=1e-12, max_iter=256))
    _metrics(zero)
    assert iou(zero.hit_mask, tiny.hit_mask) == 1.0
    assert TraceSettings(eps=0.0).eps_mesh(adf) > 0


def test_cap_1000_converges_like_256(sphere):
    """Expectation: a huge cap changes nothing for converged rays and never hangs."""
    from adf_addon.gl.metrics import iou

    adf, tracer = sphere
    camera = cam.frame_box(adf.origin, adf.size, "iso")
    big = tracer.render(camera, SIZE, TraceSettings(max_iter=1000))
    ref = tracer.render(camera, SIZE, TraceSettings(max_iter=256))
    m_big, m_ref = _metrics(big), _metrics(ref)
    assert iou(big.hit_mask, ref.hit_mask) >= 0.999
    assert m_big["capped_pixels"] <= m_ref["capped_pixels"]


@pytest.mark.parametrize("safety", [0.0, -0.5, 1.5, float("nan")])
def test_safety_outside_unit_interval_is_refused(safety):
    with pytest.raises(ParameterError, match="safety"):
        TraceSettings(safety=safety)


@pytest.mark.parametrize("fov, near", [(170.0, 0.01), (0.05, 0.01), (60.0, 1e-4)])
def test_extreme_perspective(sphere, fov, near):
    """Expectation: very wide / very narrow field of view and a 1e-4 near plane match the analytic sphere."""
    from adf_addon.gl.metrics import iou

    adf, tracer = sphere
    eye = np.array([0.0, -4.0, 0.0])
    # Narrow views look at the sphere's rim, where a wrong silhouette would show.
    # (the rim seen from 4 units away lies along asin(1/4) from the centre: x = 4 tan(asin(1/4)) at y = 0)
    target = np.array([4 * np.tan(np.arcsin(0.25)), 0.0, 0.0]) if fov < 1 else np.zeros(3)
    camera = cam.Camera(cam.look_at(eye, target, (0, 0, 1)), cam.perspective(fov, 1.0, near, 20.0))
    img = tracer.render(camera, SIZE, TraceSettings(max_iter=256))
    _metrics(img)
    expected = cam.sphere_mask(camera, SIZE, np.zeros(3), 1.0)
    assert img.hit_mask.any() and expected.any()
    if fov >= 1:
        assert iou(img.hit_mask, expected) >= 0.97
    else:
        # Zoomed to 0.003 units across, the ADF's own error (not precision) moves the rim:
        # check every hit lies on the ADF's zero level and the rim is in view.
        assert not img.hit_mask.all()
        u = img.hit[img.hit_mask][:, :3].astype(np.float64)
        d = sample(adf, adf.origin + u * adf.size)
        assert np.abs(d).max() <= 2 * TraceSettings().eps_mesh(adf)


def test_far_from_origin_renders_like_at_origin(ctx):
    """Expectation: a sphere at 1e6 (camera moved with it) gives the same silhouette as at the origin."""
    from adf_addon.gl.metrics import iou
    from adf_addon.gl.renderer import TraceRenderer

    offset = np.array([1e6, -1e6, 1e6])
    masks = []
    for shift in (np.zeros(3), offset):
        adf = _sphere_adf(offset=shift)
        camera = cam.Camera(cam.look_at(shift + [0, -4, 1], shift, (0, 0, 1)), cam.perspective(40, 1.0, 0.1, 20))
        img = TraceRenderer(adf).render(camera, SIZE)
        _metrics(img)
        masks.append(img.hit_mask)
    assert iou(masks[0], masks[1]) >= 0.999


def test_deepest_level_lookup_agrees_with_cpu(ctx):
    """Expectation: at level 12 (cell coordinates up to 4095), points on leaf faces, edges, corners and on the
    box faces find the same leaf on the GPU and CPU, no NaN, distances within float32 resolution."""
    from adf_addon.gl.conformance import boundary_points, dyadic_twin
    from adf_addon.gl.gpu_sample import GPUSampler

    tet = Mesh.from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    adf = build(tet, BuildParams(kind="boundary", max_level=12, error=1e-4))
    assert adf.info["level_reached"] == 12
    rng = np.random.default_rng(5)
    u = boundary_points(adf, 60_000, rng)
    box_faces = rng.random((4000, 3)).astype(np.float32)
    box_faces[np.arange(4000), rng.integers(0, 3, 4000)] = rng.integers(0, 2, 4000)
    u = np.concatenate([u, box_faces])
    d_gpu, _ = GPUSampler(adf).sample_u(u)
    d_cpu = sample(dyadic_twin(adf), u.astype(np.float64))
    assert np.all(np.isfinite(d_gpu))
    # Float32 trilinear blending rounds relative to the leaf's largest corner value, not to |d|.
    twin = dyadic_twin(adf)
    leaf = locate(twin, u.astype(np.float64))[0]
    scale = np.abs(twin.leaf_corner_values()[leaf]).max(axis=1).astype(np.float32)
    ulps = np.abs(d_gpu - d_cpu) / np.spacing(scale)
    print(
        f"level-12 GPU vs CPU: max {ulps.max():.2f} ulps of the largest corner,"
        f" 99.9% {np.percentile(ulps, 99.9):.2f}"
    )
    assert ulps.max() <= 8


def test_thin_part_silhouette_has_no_gaps(ctx):
    """Expectation: a needle thinner than a finest cell (1e-3 vs 0.017) still draws as an unbroken line:
    every image column it spans has a hit (ε covers the reconstruction's ≤ half-diagonal offset)."""
    from adf_addon.gl.renderer import TraceRenderer

    tm = trimesh.creation.box(extents=(1.0, 1e-3, 1e-3))
    adf = build(Mesh.from_arrays(tm.vertices, tm.faces), BuildParams(kind="surface", max_level=6))
    camera = cam.Camera(cam.look_at((0, -2.0, 0), (0, 0, 0), (0, 0, 1)), cam.perspective(40, 1.0, 0.1, 10.0))
    eps = np.sqrt(3) / 2 * adf.finest_cell
    img = TraceRenderer(adf).render(camera, (128, 128), TraceSettings(eps=eps, max_iter=256))
    _metrics(img)
    mask = img.hit_mask
    # Columns covering x in [-0.45, 0.45] of the needle (the view spans 2 * 2 tan(20°) = 1.456 units).
    half_width = 2.0 * np.tan(np.radians(20))
    cols = np.flatnonzero(np.abs((np.arange(128) + 0.5) / 128 * 2 * half_width - half_width) < 0.45)
    assert mask[:, cols].any(axis=0).all(), "the needle's silhouette is broken"
    assert mask.sum(axis=0).max() <= 12, "a 1e-3 needle must stay thin on screen"


@pytest.mark.parametrize("scale", [1e-5, 1e5])
def test_tiny_and_huge_objects_render_like_a_unit_one(ctx, scale):
    """Expectation: a sphere of radius 1e-5 or 1e5 (camera scaled with it) gives the unit sphere's silhouette."""
    from adf_addon.gl.metrics import iou
    from adf_addon.gl.renderer import TraceRenderer

    masks = []
    for s in (1.0, scale):
        tm = trimesh.creation.icosphere(subdivisions=5, radius=s)
        adf = build(Mesh.from_arrays(tm.vertices, tm.faces), BuildParams(kind="surface", max_level=6))
        eye = np.array([0.0, -4.0, 1.0]) * s
        camera = cam.Camera(cam.look_at(eye, (0, 0, 0), (0, 0, 1)), cam.perspective(40, 1.0, 0.1 * s, 20 * s))
        img = TraceRenderer(adf).render(camera, SIZE)
        _metrics(img)
        masks.append(img.hit_mask)
    assert iou(masks[0], masks[1]) >= 0.999
