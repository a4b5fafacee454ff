"""``core.crack_free``: T-junction samples constrained to the coarse leaf make the field C0 (seed 4.4.1 cracks)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import shared_mesh_path

from adf_addon.core import ADF, BuildParams, Mesh, SignedDistance, build, sample
from adf_addon.core.crack_free import constrain_t_junctions, face_jumps, t_junction_hosts
from adf_addon.core.lattice import CORNER_OFFSETS, distinct_corners, morton_decode
from adf_addon.core.stats import measure_error


def _synthetic(seed: int = 0) -> ADF:
    """L = 3: one level-1 octant, one octant of level-2 leaves, the rest of level-3 leaves; random samples.

    Random corner values make every T-junction jump, and three levels make
    chains (a level-2 leaf's corner is a T-junction of the level-1 leaf).
    """
    levels = [1] + [2] * 8 + [3] * 6 * 64
    levels = np.array(levels, dtype=np.uint8)
    span = np.left_shift(np.int64(1), 3 * (3 - levels.astype(np.int64)))
    start = np.concatenate([[0], np.cumsum(span)[:-1]])
    coord = morton_decode(start) >> (3 - levels.astype(np.int64))[:, None]
    keys, _ = distinct_corners(levels, coord, 3)
    values = np.random.default_rng(seed).normal(size=len(keys)).astype(np.float32)
    return ADF(origin=np.zeros(3), size=2.0, max_level=3, kind="boundary", leaf_level=levels, sample_value=values)


@pytest.fixture(scope="module")
def bunny():
    """A level-7 boundary ADF of the bunny (coarse crossing leaves next to fine ones) and its exact distance."""
    mesh = Mesh.from_file(shared_mesh_path("stanford-bunny.obj"))
    distance = SignedDistance(mesh)
    return build(mesh, BuildParams(kind="boundary", max_level=7, error=1e-4), distance=distance), distance


def _tolerance(adf: ADF) -> float:
    # The constrained samples are rounded to float32: a few ulps of the largest |sample|.
    return 1e-6 * float(np.abs(adf.sample_value).max())


def _both_sides_by_sample(adf: ADF, fj, delta_cells: float = 1e-6) -> np.ndarray:
    """|core.sample| difference a hair inside the fine leaf and a hair inside the coarse leaf, at the face points
    strictly inside their face (the random ones; a face corner also touches other leaves)."""
    def centre_and_span(leaf):
        span = np.left_shift(np.int64(1), adf.max_level - adf.leaf_level[leaf].astype(np.int64))[:, None]
        return (adf.leaf_coord[leaf] + 0.5) * span, span

    c_fine, s_fine = centre_and_span(fj.fine)
    c_coarse, _ = centre_and_span(fj.coarse)
    # Across a face the centres differ most along the face's axis: (s_f + s_c) / 2 against <= (s_c - s_f) / 2.
    axis = np.argmax(np.abs(c_coarse - c_fine), axis=1)
    rows = np.arange(len(axis))
    step = np.zeros_like(fj.points)
    step[rows, axis] = np.sign(c_coarse - c_fine)[rows, axis] * delta_cells
    on_fine_boundary = np.isclose(np.abs(fj.points - c_fine), 0.5 * s_fine).sum(axis=1)
    interior = on_fine_boundary == 1
    to_mesh = adf.origin, adf.finest_cell
    a = sample(adf, to_mesh[0] + (fj.points + step) * to_mesh[1])
    b = sample(adf, to_mesh[0] + (fj.points - step) * to_mesh[1])
    return np.abs(a - b)[interior]


def test_synthetic_field_becomes_continuous():
    adf = _synthetic()
    before = face_jumps(adf)
    assert before.faces > 0 and before.jump.max() > 0.1  # random samples: big cracks
    fixed = constrain_t_junctions(adf)
    after = face_jumps(fixed)
    assert after.faces == before.faces  # same octree
    assert after.jump.max() <= _tolerance(fixed)
    assert np.array_equal(fixed.leaf_level, adf.leaf_level) and fixed.sample_count == adf.sample_count
    # Both sides evaluated through the public reconstruction, a hair off the face.
    assert _both_sides_by_sample(adf, before).max() > 0.1
    assert _both_sides_by_sample(fixed, after).max() <= _tolerance(fixed) + 1e-4


def test_only_t_junctions_change():
    adf = _synthetic(1)
    fixed = constrain_t_junctions(adf)
    t_samples = np.unique(np.concatenate([s for _, s, _ in t_junction_hosts(adf)]))
    changed = np.flatnonzero(fixed.sample_value != adf.sample_value)
    assert len(changed) and np.isin(changed, t_samples).all()
    assert fixed.info["crack_free"]["t_junctions"] >= len(t_samples)
    # Constraining a continuous field changes nothing (up to float32 rounding).
    again = constrain_t_junctions(fixed)
    np.testing.assert_allclose(again.sample_value, fixed.sample_value, rtol=0, atol=_tolerance(fixed))


def test_uniform_octree_has_no_t_junctions():
    levels = np.full(64, 2, dtype=np.uint8)
    coord = morton_decode(np.arange(64))
    keys, _ = distinct_corners(levels, coord, 2)
    adf = ADF(np.zeros(3), 1.0, 2, "global", levels, np.arange(len(keys), dtype=np.float32))
    assert face_jumps(adf).faces == 0
    assert np.array_equal(constrain_t_junctions(adf).sample_value, adf.sample_value)


def test_bunny_continuous_across_every_coarse_fine_face(bunny):
    adf, distance = bunny
    before = face_jumps(adf)
    assert before.faces > 10_000 and before.jump.max() > adf.finest_cell * 1e-2
    assert before.gap.sum() > 0  # places where the two surface pieces do not meet
    fixed = constrain_t_junctions(adf)
    after = face_jumps(fixed)
    assert after.faces == before.faces
    assert after.jump.max() <= _tolerance(fixed)
    # Sign disagreements can only remain where both sides are zero up to rounding.
    tiny = np.minimum(np.abs(after.fine_value), np.abs(after.coarse_value)) <= _tolerance(fixed)
    assert after.gap.sum() <= tiny.sum()
    sides = _both_sides_by_sample(fixed, after)
    assert len(sides) > 10_000 and sides.max() <= _tolerance(fixed) + 1e-5 * adf.finest_cell


def test_bunny_error_change_is_bounded_by_the_sample_change(bunny):
    """The change in max error: every reconstructed value moves by at most the largest sample change
    (trilinear weights are a partition of unity), and in practice far less."""
    adf, distance = bunny
    fixed = constrain_t_junctions(adf)
    e0, e1 = measure_error(adf, distance, n_points=20_000), measure_error(fixed, distance, n_points=20_000)
    bound = fixed.info["crack_free"]["max_change"]
    for where in ("box", "band"):
        assert abs(e1[where]["max"] - e0[where]["max"]) <= bound + 1e-7
    # The band error (near the surface, where it is visible) grows by less than one finest cell.
    assert e1["band"]["max"] - e0["band"]["max"] < adf.finest_cell
    print(f"band max error {e0['band']['max']:.3g} -> {e1['band']['max']:.3g}, "
          f"rms {e0['band']['rms']:.3g} -> {e1['band']['rms']:.3g}, max sample change {bound:.3g}")


def test_corner_offsets_order_matches_leaf_corner():
    # The interpolation in crack_free relies on corner = dx + 2 dy + 4 dz, as lattice and sampling do.
    assert [tuple(o) for o in CORNER_OFFSETS[:3]] == [(0, 0, 0), (1, 0, 0), (0, 1, 0)]


def test_build_option_gives_the_constrained_field(bunny):
    """``BuildParams(crack_free=True)``: the same octree as a plain build, continuous, saved and reloaded as such."""
    import tempfile
    from pathlib import Path

    from adf_addon.core import storage
    from adf_addon.core.stats import summary

    adf, distance = bunny
    params = {k: adf.params[k] for k in ("kind", "max_level", "error")}
    built = build(distance.mesh, BuildParams(**params, crack_free=True), distance=distance)
    assert np.array_equal(built.leaf_level, adf.leaf_level)
    assert built.sample_value.tobytes() == constrain_t_junctions(adf).sample_value.tobytes()
    assert face_jumps(built).jump.max() <= _tolerance(built)
    assert summary(built)["crack_free"]["t_junctions"] > 0 and built.params["crack_free"] is True
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "c.npz"
        storage.save(built, path)
        again = storage.load(path)
    assert again.sample_value.tobytes() == built.sample_value.tobytes()
    assert again.info["crack_free"] == built.info["crack_free"]
    from adf_addon.core import ParameterError

    with pytest.raises(ParameterError, match="crack_free"):
        BuildParams(crack_free="yes")
