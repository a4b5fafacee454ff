"""The error threshold is a promise: fresh points measure no more than it where the build promises it."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, SignedDistance, build, sample
from adf_addon.core import threshold as rule
from adf_addon.core.build import cubic_domain
from adf_addon.core.sampling import locate
from adf_addon.core.stats import band_points


@pytest.fixture(scope="module")
def sphere():
    tm = trimesh.creation.icosphere(subdivisions=5, radius=1.0)
    mesh = Mesh.from_arrays(tm.vertices, tm.faces)
    return mesh, SignedDistance(mesh)


def _cell(mesh, level):
    return cubic_domain(mesh, BuildParams().padding)[1] / 2**level


def _max_over_promised(adf, distance, points, exact, coverage=0.5):
    err = np.abs(sample(adf, points) - exact)
    leaf, _, _ = locate(adf, points)
    promised = rule.promised_leaves(adf)[leaf]
    assert promised.mean() > coverage, "the promise must cover enough of the points to mean anything"
    return err[promised].max() / adf.info["threshold"]


def test_global_promise_at_20000_fresh_points(sphere):
    mesh, distance = sphere
    E = _cell(mesh, 5) / 4  # reachable at level 5 over most of the cube (h/16 is not: see the benchmark)
    adf = build(mesh, BuildParams(kind="global", max_level=5, error=E, thickness=0), distance=distance)
    p = adf.origin + np.random.default_rng(2024).random((20_000, 3)) * adf.size
    assert _max_over_promised(adf, distance, p, distance.signed(p)) <= 1.0


def test_surface_promise_in_the_band(sphere):
    mesh, distance = sphere
    E = _cell(mesh, 6) / 4
    adf = build(mesh, BuildParams(kind="surface", max_level=6, error=E, thickness=0), distance=distance)
    width = 2 * adf.finest_cell
    p = band_points(distance, width, 20_000, np.random.default_rng(7))
    exact = distance.signed(p)
    keep = np.abs(exact) <= width
    # E = h/16 is out of reach at most max-level leaves of a scan (reported unmet): 13% of the band is promised.
    assert _max_over_promised(adf, distance, p[keep], exact[keep], coverage=0.1) <= 1.0


def test_unreachable_threshold_is_reported(sphere):
    mesh, distance = sphere
    adf = build(mesh, BuildParams(kind="global", max_level=4, error=1e-4, thickness=0), distance=distance)
    unmet = adf.info["threshold_unmet"]
    assert unmet["leaves"] >= unmet["likely_missed_leaves"] > 0 and 0 < unmet["volume_fraction"] <= 1
    assert unmet["max_predicted_error"] > rule.MAX_LEVEL_MARGIN * 1e-4
    assert any("raise max_level or the threshold" in w for w in adf.info["warnings"])
    # A reachable one is not.
    ok = build(mesh, BuildParams(kind="surface", max_level=5, error=5e-2, thickness=0), distance=distance)
    assert ok.info["threshold_unmet"]["leaves"] == 0


def test_ancestor_estimate_is_the_builders(sphere):
    """A max-level leaf's parent estimate, read from the samples, equals the exact 19-point estimate."""
    mesh, distance = sphere
    adf = build(mesh, BuildParams(kind="global", max_level=4, error=1e-4, thickness=0), distance=distance)
    deepest = adf.leaf_level == adf.max_level
    est = rule.ancestor_estimates(adf, deepest, 1)
    i = np.flatnonzero(deepest)[::97][:20]
    parent = adf.leaf_coord[i] // 2
    cell = 2 * adf.finest_cell
    grid = rule._GRID27 / 2.0
    for k, leaf in enumerate(i):
        pts = adf.origin + (parent[k] + grid) * cell
        exact = distance.signed(pts)
        corners = exact[rule._IS_CORNER]
        t = grid[~rule._IS_CORNER]
        w = np.prod(np.where(rule._GRID27[rule._IS_CORNER][None] == 2, t[:, None], 1 - t[:, None]), axis=2)
        expect = np.abs(exact[~rule._IS_CORNER] - w @ corners).max()
        assert est[leaf] == pytest.approx(expect, rel=1e-4, abs=1e-6)


def test_old_test_breaks_the_promise(sphere):
    """The issue's case with the old 19-point test (margin 1): measured above the threshold."""
    from unittest import mock

    mesh, distance = sphere
    E = _cell(mesh, 5) / 16
    with mock.patch.object(rule, "MARGIN", 1.0):
        adf = build(mesh, BuildParams(kind="global", max_level=5, error=E, thickness=0), distance=distance)
        p = adf.origin + np.random.default_rng(2024).random((20_000, 3)) * adf.size
        assert _max_over_promised(adf, distance, p, distance.signed(p), coverage=0.3) > 1.0


def test_second_look_is_the_exact_error_at_the_octant_centres(sphere):
    """SampleCache.octant_errors: |exact - trilinear| at the children's centres, signs inherited or not."""
    from adf_addon.core import lattice
    from adf_addon.core.sample_cache import SampleCache

    mesh, distance = sphere
    origin, size = cubic_domain(mesh, BuildParams().padding)
    L, level = 6, 4
    step = size / 2**L
    coords = np.array([[7, 8, 8], [3, 8, 9], [12, 5, 6]])  # near the surface and away from it
    span = 2 ** (L - level)
    corners = origin + (coords[:, None, :] + lattice.CORNER_OFFSETS[None]) * span * step
    values, margins = distance.signed_and_margin(corners.reshape(-1, 3))
    values, margins = values.reshape(-1, 8), margins.reshape(-1, 8)
    cache = SampleCache(distance, origin, step, L)
    got = cache.octant_errors(level, coords, values, margins)
    centres = origin + (coords[:, None, :] + (2 * lattice.CORNER_OFFSETS[None] + 1) / 4.0) * span * step
    u = (2 * lattice.CORNER_OFFSETS + 1) / 4.0
    w = np.prod(np.where(lattice.CORNER_OFFSETS[None] == 1, u[:, None], 1 - u[:, None]), axis=2)  # (8, 8)
    expect = np.abs(distance.signed(centres.reshape(-1, 3)).reshape(-1, 8) - values @ w.T).max(axis=1)
    assert np.allclose(got, expect, rtol=1e-9, atol=1e-12) and len(cache) == 24


def test_second_look_keeps_the_promise_on_the_scan_with_fewer_leaves():
    """The calibration's worst case (benchmarks/threshold: bunny, surface, level 7, E = h/16): the cells one
    level above the max whose 19-point estimate lies between 0.4 E and E are looked at again and most stay
    leaves, and fresh band points still measure at most E where the threshold is promised."""
    from pathlib import Path
    from unittest import mock

    path = Path(__file__).resolve().parents[2] / "shared" / "meshes" / "stanford-bunny.obj"
    if not path.is_file():
        pytest.fail(f"real test mesh missing: {path} (CI and developers have ../shared/meshes)")
    mesh = Mesh.from_file(path)
    distance = SignedDistance(mesh)
    E = _cell(mesh, 7) / 16
    params = BuildParams(kind="surface", max_level=7, error=E, thickness=0)
    adf = build(mesh, params, distance=distance)
    with mock.patch.object(rule, "DENSE_MARGIN", None):
        every = build(mesh, params, distance=distance)
    assert adf.leaf_count < 0.97 * every.leaf_count
    width = 2 * adf.finest_cell
    p = band_points(distance, width, 20_000, np.random.default_rng(1015))
    p = p[np.all((p >= adf.origin) & (p <= adf.origin + adf.size), axis=1)]
    exact = distance.signed(p)
    keep = np.abs(exact) <= width
    # E = h/16 is out of reach at most max-level leaves of a scan (reported unmet): 13% of the band is promised.
    assert _max_over_promised(adf, distance, p[keep], exact[keep], coverage=0.1) <= 1.0
