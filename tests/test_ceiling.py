"""A level ceiling that varies with position: the builder refines each region to its own ceiling, keeps the
threshold promise region by region, saves the ceiling, and a new ceiling refines instead of rebuilding."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from adf_addon.core import BuildParams, Mesh, SignedDistance, build, sample, storage
from adf_addon.core import threshold as rule
from adf_addon.core.ceiling import LevelCeiling
from adf_addon.core.errors import ParameterError, StorageError
from adf_addon.core.rebuild import rebuild, refine
from adf_addon.core.sampling import locate
from adf_addon.core.stats import band_points


@pytest.fixture(scope="module")
def capsule():
    tm = trimesh.creation.capsule(height=6.0, radius=0.5, count=[24, 24])
    mesh = Mesh.from_arrays(tm.vertices, tm.faces)
    return mesh, SignedDistance(mesh)


def _ceiling(low=4, high=7, n=8, fine_slabs=2):
    g = np.full((n, n, n), low, np.uint8)
    g[:, :, :fine_slabs] = high  # the capsule's lower end (its axis is z)
    return LevelCeiling(g)


PARAMS = BuildParams(kind="boundary", max_level=7, error=2e-3, thickness=0)


@pytest.mark.parametrize("levels, message", [
    (np.zeros((3, 3, 3), np.uint8), "power of two"),
    (np.zeros((4, 4, 2), np.uint8), "power of two"),
    (np.zeros((128, 128, 128), np.uint8), "at most"),
    (np.full((2, 2, 2), 13, np.uint8), "0..12"),
    (np.full((2, 2, 2), 1.5), "integers"),
    (np.full((2, 2, 2), -1, np.int32), "0..12"),
])
def test_bad_ceilings_are_refused(levels, message):
    with pytest.raises(ParameterError, match=message):
        LevelCeiling(levels)


def test_at_is_the_largest_ceiling_over_the_box():
    rng = np.random.default_rng(3)
    c = LevelCeiling(rng.integers(0, 10, size=(8, 8, 8)).astype(np.uint8))
    for level in range(0, 6):
        coords = rng.integers(0, 1 << level, size=(50, 3))
        got = c.at(level, coords)
        for (x, y, z), value in zip(coords, got, strict=True):
            if level >= 3:
                s = level - 3
                want = c.levels[x >> s, y >> s, z >> s]
            else:
                s = 3 - level
                want = c.levels[x << s:(x + 1) << s, y << s:(y + 1) << s, z << s:(z + 1) << s].max()
            assert value == want, (level, x, y, z)


def test_uniform_ceiling_is_the_plain_build(capsule):
    mesh, distance = capsule
    plain = build(mesh, PARAMS, distance=distance)
    same = build(mesh, PARAMS, distance=distance, ceiling=LevelCeiling.uniform(7, grid_level=3))
    assert np.array_equal(plain.leaf_level, same.leaf_level)
    assert np.array_equal(plain.sample_value, same.sample_value)
    assert plain.info["exact_queries"] == same.info["exact_queries"]


def test_each_region_refines_to_its_own_ceiling(capsule):
    mesh, distance = capsule
    c = _ceiling()
    plain = build(mesh, PARAMS, distance=distance)
    adf = build(mesh, PARAMS, distance=distance, ceiling=c)
    assert adf.ceiling is c and adf.info["level_ceiling"]["volume_by_level"] == {"4": 0.75, "7": 0.25}
    # No leaf deeper than the ceiling over its box; the fine region reaches 7, the coarse one stops at 4.
    assert np.all(adf.leaf_level <= c.at(0, np.zeros((1, 3), np.int64))[0])
    for level in np.unique(adf.leaf_level):
        idx = np.flatnonzero(adf.leaf_level == level)
        assert np.all(level <= c.at(int(level), adf.leaf_coord[idx]))
    z_cell = adf.leaf_coord[:, 2] >> (adf.leaf_level.astype(np.int64) - 3).clip(0)
    fine = (adf.leaf_level >= 3) & (z_cell < 2)
    assert adf.leaf_level[fine].max() == 7 and adf.leaf_level[~fine & (adf.leaf_level >= 3)].max() == 4
    assert adf.leaf_count < plain.leaf_count / 2
    # Where the ceiling is the plain build's and no coarse neighbour is near, the leaves are the plain build's.
    low = plain.leaf_coord[:, 2] * (1 << (7 - plain.leaf_level.astype(np.int64))) < 128 * 2 // 8 - 16
    low_adf = adf.leaf_coord[:, 2] * (1 << (7 - adf.leaf_level.astype(np.int64))) < 128 * 2 // 8 - 16
    assert np.count_nonzero(low) == np.count_nonzero(low_adf)


def test_threshold_promise_holds_region_by_region(capsule):
    mesh, distance = capsule
    c = _ceiling(low=5)
    # A threshold the coarse region's level can meet: capped leaves are promised only well below it.
    adf = build(mesh, BuildParams(kind="boundary", max_level=7, error=0.016, thickness=0), distance=distance,
                ceiling=c)
    width = 2 * adf.finest_cell
    p = band_points(distance, width, 20_000, np.random.default_rng(11))
    exact = distance.signed(p)
    p, exact = p[np.abs(exact) <= width], exact[np.abs(exact) <= width]
    leaf, _, _ = locate(adf, p)
    promised = rule.promised_leaves(adf)[leaf]
    thresholds = rule.leaf_thresholds(adf, adf.info["threshold"])[leaf]
    err = np.abs(sample(adf, p) - exact)
    coarse = thresholds > adf.info["threshold"]
    assert promised.mean() > 0.3 and promised[coarse].mean() > 0.2
    assert (err[promised] / thresholds[promised]).max() <= 1.0
    # The coarse region's threshold is 2**2 the fine one's (two levels below the deepest).
    assert set(np.unique(thresholds)) == {adf.info["threshold"], 4 * adf.info["threshold"]}
    # Capped leaves of the coarse region are checked by the threshold report like max-level ones.
    capped = rule.capped_leaves(adf)
    assert np.any(capped & (adf.leaf_level == 5)) and np.any(capped & (adf.leaf_level == 7))
    assert adf.info["threshold_unmet"]["checked_leaves"] == int(np.count_nonzero(capped & rule.leaf_crossing(adf)))


def test_ceiling_must_reach_the_max_level(capsule):
    mesh, distance = capsule
    with pytest.raises(ParameterError, match="deepest level"):
        build(mesh, PARAMS, distance=distance, ceiling=_ceiling(high=6))


def test_ceiling_is_saved_and_checked(capsule, tmp_path):
    mesh, distance = capsule
    adf = build(mesh, PARAMS, distance=distance, ceiling=_ceiling())
    storage.save(adf, tmp_path / "a.npz")
    back = storage.load(tmp_path / "a.npz")
    assert back.ceiling == adf.ceiling and np.array_equal(back.leaf_level, adf.leaf_level)
    assert "level_ceiling" in adf.bytes_stored()
    arrays = dict(np.load(tmp_path / "a.npz"))
    arrays["level_ceiling"] = np.full((8, 8, 8), 5, np.uint8)
    with pytest.raises(StorageError, match="level_ceiling reaches level 5"):
        storage.from_arrays(arrays)
    arrays["level_ceiling"] = np.full((3, 3, 3), 7, np.uint8)
    with pytest.raises(StorageError, match="power of two"):
        storage.from_arrays(arrays)
    plain = build(mesh, PARAMS, distance=distance)
    assert "level_ceiling" not in plain.stored_arrays() and plain.ceiling is None


def test_a_new_ceiling_refines_and_equals_a_fresh_build(capsule):
    mesh, distance = capsule
    first = build(mesh, PARAMS, distance=distance, ceiling=_ceiling(), keep_source=True)
    g = first.ceiling.levels.copy()
    g[:, :, 2:4] = 6  # the view moved: a second band is needed finer
    g[:, :, 0] = 5  # and the end is needed coarser
    second = LevelCeiling(g)
    refined = refine(first, second, distance=distance)
    fresh = build(mesh, PARAMS, distance=distance, ceiling=second)
    assert np.array_equal(refined.leaf_level, fresh.leaf_level)
    assert np.array_equal(refined.sample_value, fresh.sample_value)
    assert refined.ceiling == second and refined.source is not None
    info = refined.info["rebuild"]
    assert info["incremental"] and info["reused_leaves"] > 0
    assert info["resampled_queries"] < 0.5 * fresh.info["exact_queries"]
    # A different threshold is a full build, and says why.
    other = refine(first, second, distance=distance, error=1e-3)
    assert not other.info["rebuild"]["incremental"] and "threshold" in other.info["rebuild"]["reason"]
    assert other.params["error"] == 1e-3
    # A deeper lattice cannot reuse anything.
    g8 = np.concatenate([g, g], axis=0)[:8].copy()
    g8[0, 0, 0] = 8
    deeper = refine(first, LevelCeiling(g8), distance=distance)
    assert not deeper.info["rebuild"]["incremental"] and "deeper" in deeper.info["rebuild"]["reason"]
    # No source, no refinement.
    with pytest.raises(ParameterError, match="keep_source"):
        refine(build(mesh, PARAMS, distance=distance, ceiling=_ceiling()), second)


def test_an_edit_keeps_the_ceiling(capsule):
    mesh, distance = capsule
    first = build(mesh, PARAMS, distance=distance, ceiling=_ceiling(), keep_source=True)
    v = mesh.vertices.copy()
    top = np.flatnonzero(v[:, 2] > 3.2)
    v[top, :2] *= 0.9  # a dent in the far end, inside the bounding box
    edited = Mesh.from_arrays(v, mesh.faces)
    again = rebuild(first, edited)
    fresh = build(edited, PARAMS, ceiling=first.ceiling)
    assert again.ceiling == first.ceiling and again.info["rebuild"]["incremental"]
    assert np.array_equal(again.leaf_level, fresh.leaf_level)
    assert np.array_equal(again.sample_value, fresh.sample_value)
