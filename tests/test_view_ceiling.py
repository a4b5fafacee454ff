"""``planning.view_ceiling``: the level a view needs region by region across one object, and its promise."""

import numpy as np
import pytest
import trimesh

from adf_addon.core import Mesh, SignedDistance, build
from adf_addon.core.build import cubic_domain
from adf_addon.planning import view as vp
from adf_addon.planning import view_ceiling as vc

W, H = 160, 90


@pytest.fixture(scope="module")
def row():
    """Eight closed spheres in a row along +Y, one unit apart: one mesh, one ADF."""
    s = trimesh.creation.icosphere(subdivisions=3, radius=0.3)
    v = np.concatenate([s.vertices + [0.0, i * 1.0, 0.0] for i in range(8)])
    f = np.concatenate([s.faces + i * len(s.vertices) for i in range(8)])
    return Mesh.from_arrays(v, f)


def row_camera(target_x=-0.3):
    return vp.ViewCamera.perspective((0.45, -1.5, 0.25), (target_x, 3.5, 0.0), fov_deg=40.0, width=W, height=H,
                                     near=0.05, far=100.0)


@pytest.fixture(scope="module")
def plans(row):
    probes = {}
    objects = [vp.SceneObject("row", row, np.eye(4))]
    one = vp.plan_view(objects, row_camera(), 1.0, max_level=10, probes=probes).adfs["row"]
    var = vp.plan_view(objects, row_camera(), 1.0, max_level=10, probes=probes, vary=True).adfs["row"]
    return one, var, probes


def test_box_demand_bounds_every_point_of_the_box():
    cam = row_camera()
    rng = np.random.default_rng(5)
    corners = vc.box_corners(np.array([-1.0, 0.0, -1.0]), 8.0, 3)
    demand, seen = vc.box_demand(corners, np.eye(4), 1.0, cam)
    lo, hi = corners.min(axis=1), corners.max(axis=1)
    for b in rng.choice(len(corners), 60, replace=False):
        p = lo[b] + rng.random((200, 3)) * (hi[b] - lo[b])
        inside = cam.in_view(p)
        assert not inside.any() or seen[b]  # a box with a point in view is in view
        if np.isfinite(demand[b]):
            assert cam.pixels_per_unit(p).max() <= demand[b] * (1 + 1e-12)
    # A placement's stretch scales the demand.
    twice, _ = vc.box_demand(corners, np.diag([2.0, 2.0, 2.0, 1.0]), 2.0, cam)
    assert np.all((twice >= demand) | ~np.isfinite(twice))


def test_levels_fall_with_distance_and_out_of_view(row, plans):
    one, var, _ = plans
    c = var.ceiling
    assert c is not None and c.max_level == var.level == one.level
    origin, size = cubic_domain(row, var.params.padding)
    n = 1 << c.grid_level
    # The ceiling at each sphere's centre: non-increasing along the row, and several levels apart.
    centres = np.array([[0.0, i * 1.0, 0.0] for i in range(8)])
    cells = np.floor((centres - origin) / size * n).astype(int)
    levels = [int(c.levels[x, y, z]) for x, y, z in cells]
    assert all(a >= b for a, b in zip(levels, levels[1:], strict=False)), levels
    assert levels[0] == var.level and levels[0] - levels[-1] >= 2, levels
    # Boxes wholly out of the frustum get the minimum level.
    _, seen = vc.box_demand(vc.box_corners(origin, size, c.grid_level), np.eye(4), 1.0, row_camera())
    assert (~seen).sum() > 0 and np.all(c.levels.reshape(-1)[~seen] == vp.MIN_LEVEL)
    assert var.ceiling_facts["boxes_in_view"] == int(seen.sum()) < var.ceiling_facts["boxes"]
    # A half-octave threshold, no looser than the one-level plan's, and the range a stored one may be in.
    low, high = var.threshold_range
    assert low < var.params.error <= high <= one.params.error
    assert np.log2(var.params.error) * 2 == pytest.approx(round(np.log2(var.params.error) * 2))
    assert var.accepts_threshold(var.params.error) and not var.accepts_threshold(high * 1.01)
    assert not var.accepts_threshold(low * 0.99)


def test_the_varying_adf_keeps_the_pixel_promise_with_less(row, plans):
    one, var, _ = plans
    d = SignedDistance(row)
    a = build(row, one.params, distance=d)
    b = build(row, var.params, distance=d, ceiling=var.ceiling)
    cam = row_camera()
    ea = vc.projected_error(a, d, cam, [(np.eye(4), 1.0)], n_points=20_000)
    eb = vc.projected_error(b, d, cam, [(np.eye(4), 1.0)], n_points=20_000)
    assert one.info["meets_target"] and eb["points"] > 10_000
    assert eb["max"] <= 1.0 and ea["max"] <= 1.0, (ea, eb)
    assert b.bytes_stored()["total"] <= 0.6 * a.bytes_stored()["total"]


def test_a_small_object_gets_no_ceiling(plans):
    probes = plans[2]
    s = trimesh.creation.icosphere(subdivisions=3, radius=0.3)
    mesh = Mesh.from_arrays(s.vertices, s.faces)
    far = np.eye(4)
    far[:3, 3] = (0.0, 30.0, 0.0)
    planned = vp.plan_view([vp.SceneObject("far", mesh, far)], row_camera(), 1.0, max_level=10, probes=probes,
                           vary=True).adfs["far"]
    assert planned.ceiling is None and planned.ceiling_facts is None and planned.threshold_range is None


def test_a_budget_relaxes_the_ceiling_with_the_level(row, plans):
    one, var, probes = plans
    objects = [vp.SceneObject("row", row, np.eye(4))]
    budget = var.predicted_gpu_bytes / 4 / 2**20
    tight = vp.plan_view(objects, row_camera(), 1.0, max_level=10, probes=probes, vary=True,
                         gpu_budget_mb=budget).adfs["row"]
    assert tight.relaxed and tight.level < var.level
    # The relaxed plan keeps a ceiling, cut at its new level, with that level's threshold range.
    assert tight.ceiling is not None and tight.ceiling.max_level == tight.level
    assert np.all(tight.ceiling.levels <= var.ceiling.levels)
    low, high = tight.threshold_range
    assert low < tight.params.error <= high
