"""``planning.view``: cameras, what they see, and the per-object plan (pixel error -> target error -> settings)."""

import math

import numpy as np
import pytest

from adf_addon.cli.demo_shapes import demo_mesh
from adf_addon.core import ParameterError, SignedDistance, build
from adf_addon.core.stats import measure_error
from adf_addon.planning import view as vp
from adf_addon.planning.target import plan

W, H = 960, 540


@pytest.fixture(scope="module")
def torus():
    return demo_mesh("torus")


@pytest.fixture(scope="module")
def probes():
    return {}


def camera(**kw):
    """At the origin looking down +Y (Z up), 40 degrees across the 960-pixel side."""
    return vp.ViewCamera.perspective((0.0, 0.0, 0.0), (0.0, 1.0, 0.0), fov_deg=40.0, width=W, height=H, **kw)


def placed(mesh, position, scale=1.0, name=None, key=None):
    world = np.eye(4)
    world[:3, :3] = np.diag(np.broadcast_to(np.asarray(scale, dtype=float), 3))
    world[:3, 3] = position
    return vp.SceneObject(name or f"at {position}", mesh, world, key=key)


def test_the_field_of_view_spans_the_wider_side():
    cam = camera()
    edge = np.array([[math.tan(math.radians(20.0)) * 10.0, 10.0, 0.0]])
    np.testing.assert_allclose(cam.pixels(edge), [[W, H / 2]], atol=1e-9)
    assert cam.in_view(edge * [0.999, 1, 1])[0] and not cam.in_view(edge * [1.001, 1, 1])[0]
    assert cam.focal_px == pytest.approx((W / 2) / math.tan(math.radians(20.0)))


def test_pixels_per_unit_is_the_largest_screen_stretch():
    cam = camera()
    f = cam.focal_px
    on_axis = cam.pixels_per_unit(np.array([[0.0, 4.0, 0.0]]))[0]
    assert on_axis == pytest.approx(f / 4.0)
    # Off axis the projection's Jacobian stretches more (r / z^2): checked by finite differences.
    p = np.array([1.3, 4.0, -0.8])
    rng = np.random.default_rng(1)
    dirs = rng.normal(size=(4000, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    h = 1e-6
    moved = np.linalg.norm(cam.pixels(p + h * dirs) - cam.pixels(p[None]), axis=1) / h
    predicted = cam.pixels_per_unit(p[None])[0]
    assert moved.max() <= predicted * (1 + 1e-4) and moved.max() >= 0.99 * predicted
    assert predicted > f / 4.0
    ortho = vp.ViewCamera.orthographic((0, 0, 0), (0, 1, 0), scale=8.0, width=W, height=H)
    np.testing.assert_allclose(ortho.pixels_per_unit(np.array([[0, 2.0, 0], [3, 50.0, 1]])), W / 8.0)


def test_what_the_camera_does_not_see(torus):
    cam = camera(far=100.0)
    assert vp.see(placed(torus, (0, -5, 0)), cam).reason == vp.SKIP_BEHIND
    assert vp.see(placed(torus, (40, 5, 0)), cam).reason == vp.SKIP_OUTSIDE
    assert vp.see(placed(torus, (0, 150, 0)), cam).reason == vp.SKIP_FAR
    assert vp.see(placed(torus, (0, 5, 0), scale=(1.0, 0.0, 1.0)), cam).reason == vp.SKIP_ZERO_SCALE
    # A sphere around the eye: the camera is inside it, mirrored or not.
    sphere = demo_mesh("sphere")
    assert vp.see(placed(sphere, (0, 0.2, 0)), cam).reason == vp.SKIP_INSIDE
    assert vp.see(placed(sphere, (0, 0.2, 0), scale=(-1.0, 1.0, 1.0)), cam).reason == vp.SKIP_INSIDE
    assert vp.see(placed(sphere, (0, 0.2, 0), scale=(0.1, 0.1, 0.1)), cam).visible  # a small one ahead
    # In the torus's hole (a ring in the XY plane around the eye): not inside the solid, the ring ahead is seen.
    ring = vp.see(placed(torus, (0, 0, 0), scale=5.0), cam)
    assert ring.visible and ring.distance == pytest.approx(5 * 0.65, rel=1e-3)


def test_a_visible_object_demands_pixels_per_local_unit_from_its_nearest_point(torus):
    cam = camera()
    p = vp.see(placed(torus, (0, 10, 0), scale=(0.5, 0.5, 2.0)), cam)
    assert p.visible and p.stretch == pytest.approx(2.0)
    near = 10.0 - 0.5 * 1.35  # the torus's nearest point (outer radius 1.35, scaled by 0.5 along y)
    assert p.distance == pytest.approx(near, rel=1e-3)
    assert p.px_per_world == pytest.approx(cam.focal_px / near, rel=0.02)
    assert p.px_per_local == pytest.approx(2.0 * p.px_per_world)
    assert 0 < p.screen_area < W * H
    # A mirror image is as near and as demanding; a rotated uniform scale uses the cached local tree.
    m = vp.see(placed(torus, (0, 10, 0), scale=(-0.5, 0.5, 2.0)), cam)
    assert m.distance == pytest.approx(p.distance) and m.px_per_local == pytest.approx(p.px_per_local, rel=1e-6)
    rot = placed(torus, (0, 10, 0))
    c, s_ = math.cos(0.7), math.sin(0.7)
    rot.world[:3, :3] = 0.5 * np.array([[1, 0, 0], [0, c, -s_], [0, s_, c]])
    r = vp.see(rot, cam)
    exact = np.linalg.norm(vp.surface_samples(torus, 0) @ rot.world[:3, :3].T + rot.world[:3, 3], axis=1).min()
    assert r.distance <= exact + 1e-12 and r.distance == pytest.approx(exact, rel=1e-2)


def test_levels_never_increase_with_distance_and_the_target_is_the_plans(torus, probes):
    cam = camera()
    objects = [placed(torus, (0, d, 0), scale=0.3, name=f"t{d}") for d in (3, 6, 12, 24, 48)]
    objects += [placed(torus, (0, -4, 0), name="behind"), placed(torus, (30, 4, 0), name="outside")]
    result = vp.plan_view(objects, cam, 1.0, probes=probes)
    rows = {r["name"]: r for r in result.rows()}
    levels = [rows[f"t{d}"]["level"] for d in (3, 6, 12, 24, 48)]
    assert all(a >= b for a, b in zip(levels, levels[1:], strict=False)) and levels[0] > levels[-1], levels
    assert not rows["behind"]["built"] and not rows["outside"]["built"]
    assert set(result.adfs) == {f"t{d}" for d in (3, 6, 12, 24, 48)}
    for a in result.adfs.values():
        # pixel error -> local target -> the target planner with that target: the same settings.
        assert a.target_error == pytest.approx(1.0 / a.px_per_local)
        params, info = plan(a.mesh, vp.BuildParams(kind="boundary", max_level=12, target_error=a.target_error),
                            probe_result=probes[a.mesh.content_hash])
        assert (params.max_level, params.error) == (a.level, a.threshold)
        assert a.predicted_pixel_error <= 1.0 and info["meets_target"]
    assert result.fits and result.gpu_budget_bytes is None and not result.relaxed


def test_placements_of_one_key_share_the_most_demanding_plan(torus, probes):
    cam = camera()
    far = placed(torus, (0, 30, 0), scale=0.3, name="far", key="rock")
    near = placed(torus, (1, 5, 0), scale=0.3, name="near", key="rock")
    shared = vp.plan_view([far, near], cam, 1.0, probes=probes)
    alone = vp.plan_view([near], cam, 1.0, probes=probes)
    assert list(shared.adfs) == ["rock"] and shared.adfs["rock"].names == ["far", "near"]
    assert shared.adfs["rock"].level == alone.adfs["rock"].level
    assert shared.adfs["rock"].px_per_local == pytest.approx(alone.adfs["rock"].px_per_local)
    assert [r["shared_with"] for r in shared.rows()] == [["near"], ["far"]]


def test_a_budget_relaxes_the_smallest_on_screen_first_and_fits(torus, probes):
    cam = camera()
    objects = [placed(torus, (0.3 * d, d, 0), scale=0.3, name=f"t{d}") for d in (3, 6, 12, 24)]
    free = vp.plan_view(objects, cam, 1.0, probes=probes)
    half = free.predicted_gpu_bytes / 2 / vp.MIB
    tight = vp.plan_view(objects, cam, 1.0, probes=probes, gpu_budget_mb=half)
    assert tight.fits and tight.predicted_gpu_bytes <= half * vp.MIB
    assert tight.unconstrained_gpu_bytes == free.predicted_gpu_bytes
    assert tight.relaxed
    for a in tight.relaxed:  # coarser than asked for, and the plan says by how much
        assert a.level < free.adfs[a.key].level
        assert a.predicted_pixel_error > free.adfs[a.key].predicted_pixel_error
    summary = tight.summary()
    assert summary["relaxed"] == {a.key: a.predicted_pixel_error for a in tight.relaxed}
    by_area = sorted(tight.adfs.values(), key=lambda a: a.screen_area)
    # The smallest on screen is relaxed whenever anything is, and never less than a larger one.
    assert by_area[0].relaxed
    drops = [free.adfs[a.key].level - a.level for a in by_area]
    assert all(a >= b for a, b in zip(drops, drops[1:], strict=False)), drops
    # Nothing relaxed more than the fit needs: one level finer would break the budget,
    # or would leave it relaxed less than a larger one on screen.
    for i, a in enumerate(by_area):
        if not a.relaxed:
            continue
        finer = vp.plan_view(objects, cam, 1.0, probes=probes, max_level=a.level + 1)
        extra = finer.adfs[a.key].predicted_gpu_bytes - a.predicted_gpu_bytes
        breaks_budget = tight.predicted_gpu_bytes + extra > tight.gpu_budget_bytes
        breaks_order = any(drops[i] - 1 < d for d in drops[i + 1:])
        assert breaks_budget or breaks_order, a.key
    # An impossible budget: everything at the coarsest level, and the plan says it does not fit.
    tiny = vp.plan_view(objects, cam, 1.0, probes=probes, gpu_budget_mb=1e-6)
    assert not tiny.fits and all(a.level == vp.MIN_LEVEL for a in tiny.adfs.values())


def test_the_built_adf_meets_the_pixel_error(torus, probes):
    cam = camera()
    result = vp.plan_view([placed(torus, (0, 12, 0), scale=0.3, name="t")], cam, 1.0, probes=probes)
    a = result.adfs["t"]
    dist = SignedDistance(torus)
    adf = build(torus, a.params, distance=dist)
    band = measure_error(adf, dist, n_points=20_000)["band"]["max"]
    assert a.pixel_error_of(band) <= 1.5, (a.level, band, a.px_per_local)


def test_orthographic_cameras_plan_with_a_constant_scale(torus, probes):
    cam = vp.ViewCamera.orthographic((0, 0, 0), (0, 1, 0), scale=6.0, width=W, height=H)
    objects = [placed(torus, (0, d, 0), scale=0.3, name=f"t{d}") for d in (3, 30)]
    result = vp.plan_view(objects, cam, 1.0, probes=probes)
    assert result.adfs["t3"].level == result.adfs["t30"].level
    assert result.adfs["t3"].px_per_local == pytest.approx(0.3 * W / 6.0)


@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf"), True, "1"])
def test_bad_pixel_errors_are_refused(torus, value):
    with pytest.raises(ParameterError, match="pixel error must be a positive number"):
        vp.plan_view([placed(torus, (0, 5, 0))], camera(), value)


def test_bad_settings_are_refused(torus):
    obj = placed(torus, (0, 5, 0))
    with pytest.raises(ParameterError, match="trade-off model"):
        vp.plan_view([obj], camera(), 1.0, kind="global")
    with pytest.raises(ParameterError, match="GPU budget"):
        vp.plan_view([obj], camera(), 1.0, gpu_budget_mb=-1.0)
    with pytest.raises(ParameterError, match="levels"):
        vp.plan_view([obj], camera(), 1.0, max_level=13)
    with pytest.raises(ParameterError, match="resolution"):
        vp.ViewCamera.perspective((0, 0, 0), (0, 1, 0), width=0)
    with pytest.raises(ParameterError, match="field of view"):
        vp.ViewCamera.perspective((0, 0, 0), (0, 1, 0), fov_deg=0.0)
    with pytest.raises(ParameterError, match="differ"):
        vp.ViewCamera.perspective((0, 0, 0), (0, 0, 0))


def test_nothing_in_view_plans_nothing(torus):
    result = vp.plan_view([placed(torus, (0, -5, 0))], camera(), 1.0)
    assert not result.adfs and result.fits and result.predicted_gpu_bytes == 0
    assert result.rows()[0]["skipped"] == vp.SKIP_BEHIND
