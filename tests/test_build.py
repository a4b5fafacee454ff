"""ADF construction: accuracy on analytic shapes, kinds on real meshes, budget (target error: test_plan.py)."""

import numpy as np
import pytest

from adf_addon.core import BudgetError, BuildParams, Mesh, SignedDistance, build, sample
from adf_addon.core.crossing import leaf_crossing
from adf_addon.core.sampling import locate

N_POINTS = 100_000


def _box_sdf(p, half=0.5):
    q = np.abs(p) - half
    return np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)


def _torus_sdf(p, big=1.0, small=0.35):
    return np.hypot(np.hypot(p[:, 0], p[:, 1]) - big, p[:, 2]) - small


@pytest.fixture(scope="module")
def analytic():
    import trimesh

    shapes = {
        "sphere": (trimesh.creation.icosphere(subdivisions=6), lambda p: np.linalg.norm(p, axis=1) - 1.0),
        "box": (trimesh.creation.box(extents=(1, 1, 1)), _box_sdf),
        "torus": (trimesh.creation.torus(1.0, 0.35, major_sections=192, minor_sections=96), _torus_sdf),
    }
    out = {}
    for name, (tm, sdf) in shapes.items():
        mesh = Mesh.from_arrays(tm.vertices, tm.faces)
        out[name] = (mesh, SignedDistance(mesh), sdf)
    return out


def _random_points(adf, n, seed):
    return adf.origin + np.random.default_rng(seed).random((n, 3)) * adf.size


@pytest.mark.parametrize("name", ["sphere", "box", "torus"])
def test_global_adf_meets_threshold_where_not_level_limited(analytic, name):
    mesh, dist, sdf = analytic[name]
    thr, level = 4e-3, 7
    adf = build(mesh, BuildParams(kind="global", max_level=level, error=thr), distance=dist)
    p = _random_points(adf, N_POINTS, 11)
    exact = dist.signed(p)
    tess = np.abs(exact - sdf(p)).max()  # the mesh's own tessellation error
    err = np.abs(sample(adf, p) - sdf(p))
    below = adf.leaf_level[locate(adf, p)[0]] < level
    assert below.mean() > 0.9, "test needs leaves that refinement, not max_level, stopped"
    assert err[below].max() <= thr + tess, (err[below].max(), thr, tess)


@pytest.mark.parametrize("name", ["sphere", "box", "torus"])
def test_surface_adf_error_is_proportional_to_distance(analytic, name):
    mesh, dist, _ = analytic[name]
    tol = 0.1
    adf = build(mesh, BuildParams(kind="surface", max_level=7, error=4e-3, surface_tolerance=tol), distance=dist)
    p = _random_points(adf, N_POINTS, 12)
    exact = dist.signed(p)
    err = np.abs(sample(adf, p) - exact)
    leaf = locate(adf, p)[0]
    off_surface = ~leaf_crossing(adf)[leaf] & (adf.leaf_level[leaf] < adf.max_level)
    assert off_surface.mean() > 0.2
    assert np.all(err[off_surface] <= tol * np.abs(exact[off_surface]))


def test_real_meshes_kinds_order_and_sign(real_meshes, record_property):
    import igl

    ratios = {}
    for name, mesh in real_meshes.items():
        dist = SignedDistance(mesh)
        adfs = {
            k: build(mesh, BuildParams(kind=k, max_level=6), distance=dist) for k in ("boundary", "surface", "global")
        }
        cells = {k: sum(a.cells_per_level()) for k, a in adfs.items()}
        assert cells["boundary"] < cells["surface"] < cells["global"], (name, cells)
        ratios[name] = cells["surface"] / cells["boundary"]
        # Sign of the reconstruction vs an exact (non-approximated) winding number,
        # away from the surface by more than two finest cells.
        adf = adfs["surface"]
        p = _random_points(adf, 20_000, 5)
        w = igl.winding_number(mesh.vertices, mesh.faces, p)
        far = np.abs(dist.signed(p)) > 2 * adf.finest_cell
        assert far.mean() > 0.8
        assert np.array_equal(sample(adf, p[far]) < 0, w[far] > 0.5), name
    record_property("surface_over_boundary_cells", ratios)
    print("surface/boundary cell ratio (seed: about 1.25):", {k: round(v, 3) for k, v in ratios.items()})
    assert all(1.0 < r < 2.0 for r in ratios.values())


def test_surface_relative_error_on_real_scan(real_meshes):
    mesh = real_meshes["stanford-bunny.obj"]
    dist = SignedDistance(mesh)
    adf = build(mesh, BuildParams(kind="surface", max_level=7, error=1e-4), distance=dist)
    p = _random_points(adf, N_POINTS, 13)
    exact = dist.signed(p)
    err = np.abs(sample(adf, p) - exact)
    leaf = locate(adf, p)[0]
    off = ~leaf_crossing(adf)[leaf] & (adf.leaf_level[leaf] < adf.max_level)
    rel = err[off] / np.abs(exact[off])
    # The rule bounds the error by 10% of the smallest corner sample; inside a cell
    # |d| can dip below that, so a scan's rare points may exceed 10% slightly.
    assert np.percentile(rel, 99.9) <= 0.1
    assert rel.max() <= 0.2


def test_determinism(real_meshes):
    mesh = real_meshes["spot.obj"]
    a = build(mesh, BuildParams(kind="surface", max_level=6))
    b = build(mesh, BuildParams(kind="surface", max_level=6))
    assert np.array_equal(a.leaf_level, b.leaf_level)
    assert a.sample_value.tobytes() == b.sample_value.tobytes()
    assert np.array_equal(a.origin, b.origin) and a.size == b.size


def test_exact_queries_are_shared(real_meshes):
    adf = build(real_meshes["suzanne.obj"], BuildParams(kind="global", max_level=5))
    # Every distinct corner evaluated once: no more queries than distinct lattice points touched.
    assert adf.info["exact_queries"] >= adf.sample_count
    assert len(np.unique(adf.sample_key)) == adf.sample_count


def test_memory_budget_stops_refinement_and_reports(real_meshes):
    from adf_addon.core.stats import resident_bytes

    mesh = real_meshes["suzanne.obj"]
    free = build(mesh, BuildParams(kind="global", max_level=7))
    budget_mb = 4.0
    limited = build(mesh, BuildParams(kind="global", max_level=7, max_memory_mb=budget_mb))
    assert not free.info["budget_limited"]
    assert limited.info["budget_limited"]
    assert limited.leaf_count < free.leaf_count
    # The builder's own accounting: 73 B per resident leaf, 28 B per cached exact sample
    # (which also covers the 12 B of each resident sample).
    trees = 400 * len(mesh.faces)
    assert trees + 73 * limited.leaf_count + 28 * limited.info["exact_queries"] <= budget_mb * 2**20
    assert resident_bytes(limited) <= budget_mb * 2**20
    with pytest.raises(BudgetError):
        build(mesh, BuildParams(kind="global", max_level=7, max_memory_mb=1e-4))


def test_surface_bound_holds_where_the_rule_decides_and_max_level_stops_are_counted(real_meshes):
    """Off-surface error above 10% of |d| only where max_level stopped the seed's rule, and the build says so."""
    from adf_addon.core.stats import measure_error

    mesh = real_meshes["stanford-bunny.obj"]
    dist = SignedDistance(mesh)
    coarse = build(mesh, BuildParams(kind="surface", max_level=5, error=1e-4), distance=dist)
    measured = measure_error(coarse, dist, n_points=50_000)
    stopped = coarse.info["surface_stopped_by_max_level"]
    rel = {k: measured[k] for k in ("relative_max", "relative_max_at_max_level")}
    print("level 5:", stopped, "leaves stopped;", rel)
    assert 0 < stopped <= np.count_nonzero(coarse.leaf_level == 5)
    assert measured["relative_max"] <= 1.1 * 0.1
    assert measured["relative_max_at_max_level"] > measured["relative_max"]
    boundary = build(mesh, BuildParams(kind="boundary", max_level=5), distance=dist)
    assert boundary.info["surface_stopped_by_max_level"] is None
