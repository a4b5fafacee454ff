"""Numerical stability of the core at the extremes: scale, offset, flat and thin geometry, parameters.

Each case states its expectation; docs/limits.md lists them with the measured values.
"""

import numpy as np
import pytest

from adf_addon.core import BuildParams, Mesh, ParameterError, SignedDistance, build, sample
from adf_addon.core.stats import band_points


def _sphere(radius=1.0, offset=(0.0, 0.0, 0.0), subdivisions=4):
    import trimesh

    tm = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    return Mesh.from_arrays(tm.vertices + np.asarray(offset), tm.faces)


def _relative_band_error(mesh, level=6):
    dist = SignedDistance(mesh)
    adf = build(mesh, BuildParams(kind="surface", max_level=level), distance=dist)
    p = band_points(dist, 2 * adf.finest_cell, 20_000, np.random.default_rng(0))
    err = np.abs(sample(adf, p) - dist.signed(p))
    return float(err.max() / adf.size), adf


@pytest.mark.parametrize("scale", [1e-5, 1e-2, 1e2, 1e5])
def test_error_scales_with_the_object(scale):
    """Expectation: the band error relative to the object size does not change with scale."""
    ref, _ = _relative_band_error(_sphere(1.0))
    rel, adf = _relative_band_error(_sphere(scale))
    assert rel == pytest.approx(ref, rel=1e-3, abs=1e-7)
    assert np.all(np.isfinite(adf.sample_value))


@pytest.mark.parametrize("offset", [1e3, 1e6])
def test_far_from_origin_keeps_precision(offset):
    """Expectation: a unit sphere 1e6 away is as accurate as at the origin (coordinates are relative)."""
    ref, _ = _relative_band_error(_sphere(1.0))
    rel, _ = _relative_band_error(_sphere(1.0, offset=(offset, -offset, offset)))
    assert rel == pytest.approx(ref, rel=1e-2, abs=1e-6)


def test_small_object_far_from_origin():
    """Expectation: a 1e-3 sphere at 1e6 is as accurate, relative to its size, as a unit sphere at 0."""
    ref, _ = _relative_band_error(_sphere(1.0))
    rel, adf = _relative_band_error(_sphere(1e-3, offset=(1e6, 0, 0)))
    assert rel == pytest.approx(ref, rel=1e-2)
    assert adf.size < 0.01


def _plane():
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    return Mesh.from_arrays(v, [[0, 1, 2], [0, 2, 3]])


def test_flat_mesh_is_an_unsigned_sheet_in_a_cube():
    """Expectation: zero thickness still gets a cubic domain; without the sheet shell the field is >= 0 and 0
    on the sheet; with it (the default, tol.sheet_thickness_cells thick) the sheet is inside its shell."""
    from adf_addon.core.tolerance import tol

    mesh = _plane()
    adf = build(mesh, BuildParams(kind="surface", max_level=6, thickness=0.0))
    assert adf.size > 2.0
    assert np.all(adf.sample_value >= 0)
    p = np.random.default_rng(1).uniform(-0.9, 0.9, (2000, 3)) * [1, 1, 0]
    assert np.abs(sample(adf, p)).max() <= adf.finest_cell
    shell = build(mesh, BuildParams(kind="surface", max_level=6))
    assert shell.info["sheets"]["faces"] == 2
    half = 0.5 * tol.sheet_thickness_cells * shell.finest_cell
    assert np.all(shell.sample_value >= -half - 1e-6)
    np.testing.assert_allclose(sample(shell, p), -half, atol=1e-6)  # on a lattice plane


def test_single_triangle_and_outline():
    """Expectation: a lone triangle builds; its reconstruction is 0 on the triangle within a finest cell."""
    tri = Mesh.from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
    adf = build(tri, BuildParams(kind="boundary", max_level=6))
    assert np.abs(sample(adf, np.array([[0.25, 0.25, 0.0]]))).max() <= adf.finest_cell


def test_needle_thinner_than_the_finest_cell():
    """Expectation: a 1e-4-thick needle is kept within half a finest-cell diagonal (it cannot vanish)."""
    import trimesh

    tm = trimesh.creation.box(extents=(1.0, 1e-4, 1e-4))
    adf = build(Mesh.from_arrays(tm.vertices, tm.faces), BuildParams(kind="surface", max_level=6))
    on_axis = np.stack([np.linspace(-0.45, 0.45, 200), np.zeros(200), np.zeros(200)], axis=1)
    assert sample(adf, on_axis).max() <= np.sqrt(3) / 2 * adf.finest_cell


def test_nearly_coincident_parallel_sheets():
    """Expectation: two sheets 1e-7 apart are found as one zero level within a finest cell; the field is finite.

    Their winding numbers add up (about 1 just below the pair), so the sign follows
    the generalized winding number there: documented in docs/limits.md.
    """
    v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
    v = np.vstack([v, v + [0, 0, 1e-7]])
    mesh = Mesh.from_arrays(v, [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]])
    adf = build(mesh, BuildParams(kind="surface", max_level=6))
    assert np.all(np.isfinite(adf.sample_value))
    p = np.random.default_rng(2).uniform(-0.9, 0.9, (2000, 3)) * [1, 1, 0]
    assert np.abs(sample(adf, p)).max() <= adf.finest_cell


def test_self_intersecting_and_multi_shell():
    """Expectation: overlapping shells give their union (winding number 2 is inside), disjoint shells both count."""
    import trimesh

    a = trimesh.creation.icosphere(subdivisions=4)
    b = a.copy()
    b.apply_translation([1.0, 0, 0])
    c = a.copy()
    c.apply_translation([4.0, 0, 0])
    tm = trimesh.util.concatenate([a, b, c])
    adf = build(Mesh.from_arrays(tm.vertices, tm.faces), BuildParams(kind="surface", max_level=7))
    # Distances count every triangle, internal ones too: |d| = min over the shells.
    p = np.array([[0.5, 0, 0], [-0.6, 0, 0], [4.0, 0, 0], [2.5, 0, 0]])
    expected = np.array([-0.5, -0.4, -1.0, 0.5])
    assert np.allclose(sample(adf, p), expected, atol=2 * adf.finest_cell + 0.01)


def test_inverted_normals_are_repaired():
    """Expectation: an inside-out sphere is flipped (documented repair) and gives the same field."""
    import trimesh

    tm = trimesh.creation.icosphere(subdivisions=4)
    inverted = Mesh.from_arrays(tm.vertices, tm.faces[:, ::-1])
    assert inverted.repairs["inverted_orientation"]
    adf = build(inverted, BuildParams(kind="surface", max_level=5))
    assert sample(adf, np.zeros((1, 3)))[0] < -0.9


def test_max_level_zero_and_huge_error():
    """Expectation: level 0 is one cell with 8 samples; an error larger than the object stops at the root."""
    mesh = _sphere()
    assert build(mesh, BuildParams(kind="global", max_level=0)).leaf_count == 1
    coarse = build(mesh, BuildParams(kind="global", max_level=8, error=100.0))
    assert coarse.leaf_count == 1 and coarse.sample_count == 8


def test_zero_error_and_below_float32_resolution_refine_to_max_level():
    mesh = _sphere()
    zero = build(mesh, BuildParams(kind="boundary", max_level=5, error=0.0))
    tiny = build(mesh, BuildParams(kind="boundary", max_level=5, error=1e-12))
    assert zero.info["level_reached"] == 5 and np.array_equal(zero.leaf_level, tiny.leaf_level)
    assert any("float32 resolution" in w for w in tiny.info["warnings"])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"error": -1.0},
        {"error": float("nan")},
        {"error": float("inf")},
        {"target_error": 0.0},
        {"surface_tolerance": -0.1},
        {"surface_tolerance": 1.5},
        {"max_level": -1},
        {"max_level": 13},
        {"max_level": 2.5},
        {"max_memory_mb": 0},
        {"kind": "volume"},
    ],
)
def test_bad_parameters_raise(kwargs):
    with pytest.raises(ParameterError):
        BuildParams(**kwargs)


@pytest.mark.parametrize("tolerance", [0.0, 1.0])
def test_surface_tolerance_extremes(tolerance):
    """Expectation: tolerance 0 refines every cell to max_level (like a dense grid); 1 keeps far cells coarse."""
    mesh = _sphere()
    adf = build(mesh, BuildParams(kind="surface", max_level=4, surface_tolerance=tolerance))
    if tolerance == 0.0:
        assert adf.leaf_count == 8**4
    else:
        assert adf.leaf_count < build(mesh, BuildParams(kind="surface", max_level=4)).leaf_count


@pytest.fixture(scope="module")
def million_triangles():
    import trimesh

    tm = trimesh.creation.icosphere(subdivisions=8)  # 1,310,720 triangles
    return Mesh.from_arrays(tm.vertices, tm.faces)


def test_million_triangle_mesh_refused_when_the_budget_cannot_hold_its_trees(million_triangles):
    """Expectation: a clear BudgetError before any tree is built (no allocation past the budget)."""
    from adf_addon.core import BudgetError

    with pytest.raises(BudgetError, match="1,310,720 triangles"):
        build(million_triangles, BuildParams(kind="surface", max_level=6, max_memory_mb=256))


def test_million_triangle_mesh_builds_with_progress_within_budget(million_triangles):
    """Expectation: progress reported, monotone, ending at 1; the budget holds trees + cache + ADF."""
    seen = []
    budget_mb = 600
    adf = build(
        million_triangles,
        BuildParams(kind="surface", max_level=6, max_memory_mb=budget_mb),
        progress=lambda phase, f: seen.append((phase, f)),
    )
    fractions = [f for phase, f in seen if phase == "build"]
    assert fractions == sorted(fractions) and seen[-1] == ("assemble", 1.0)
    used = 400 * len(million_triangles.faces) + 73 * adf.leaf_count + 28 * adf.info["exact_queries"]
    assert used <= budget_mb * 2**20
    assert np.abs(sample(adf, np.zeros((1, 3))) + 1.0).max() < 0.01
