"""CPU reconstruction on hand-made octrees: lookup, trilinear interpolation and gradient are exact for linear fields."""

import numpy as np
import pytest

from adf_addon.core import ADF, StorageError, gradient, sample
from adf_addon.core.sampling import leaf_level_at

GRAD = np.array([0.3, -1.2, 0.7])


def _linear_adf(levels, max_level, origin=(-1.0, 2.0, 0.5), size=4.0):
    """An ADF whose samples hold f(p) = GRAD . p + 0.25 on the given leaf levels."""
    from adf_addon.core import lattice

    lv = np.array(levels, dtype=np.uint8)
    span = np.left_shift(1, 3 * (max_level - lv.astype(np.int64)))
    start = np.concatenate([[0], np.cumsum(span)[:-1]])
    coord = lattice.morton_decode(start) >> (max_level - lv.astype(np.int64))[:, None]
    keys, _ = lattice.distinct_corners(lv, coord, max_level)
    pos = np.asarray(origin) + lattice.lattice_of_keys(keys, max_level) * (size / 2**max_level)
    return ADF(origin, size, max_level, "global", lv, (pos @ GRAD + 0.25).astype(np.float32))


# Root split; its first child split again; the last grandchild of that split once more.
MIXED = [2] * 7 + [3] * 8 + [1] * 7


def test_mixed_levels_reconstruct_linear_field_exactly():
    adf = _linear_adf(MIXED, 3)
    rng = np.random.default_rng(0)
    p = adf.origin + rng.random((20000, 3)) * adf.size
    assert np.allclose(sample(adf, p), p @ GRAD + 0.25, atol=1e-5)
    assert np.allclose(gradient(adf, p), GRAD, atol=1e-5)
    assert set(np.unique(leaf_level_at(adf, p))) == {1, 2, 3}


def test_points_on_faces_edges_corners_and_box_faces():
    adf = _linear_adf(MIXED, 3)
    # Every lattice point of the finest level, box faces included.
    g = np.arange(9) / 8.0
    p = adf.origin + np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3) * adf.size
    assert np.allclose(sample(adf, p), p @ GRAD + 0.25, atol=1e-5)


def test_outside_points_add_distance_to_the_cube():
    adf = _linear_adf([0], 0)
    corner = adf.origin + adf.size
    p = np.array([corner + [1.0, 0, 0]])
    assert np.allclose(sample(adf, p), corner @ GRAD + 0.25 + 1.0, atol=1e-5)


def test_leaf_corners_reproduce_their_samples(real_meshes):
    from adf_addon.core import BuildParams, build, lattice

    adf = build(real_meshes["teapot.obj"], BuildParams(kind="surface", max_level=6))
    # Each leaf corner, nudged into its own leaf (a T-junction sample on a coarse
    # leaf's face is not that leaf's corner: that is the seed's C0 crack).
    span = np.left_shift(1, adf.max_level - adf.leaf_level.astype(np.int64))[:, None, None]
    corners = lattice.corner_lattice(adf.leaf_level, adf.leaf_coord, adf.max_level)
    inward = (0.5 - lattice.CORNER_OFFSETS[None]) * 1e-6 * span
    p = adf.origin + (corners + inward).reshape(-1, 3) * adf.finest_cell
    got, stored = sample(adf, p).reshape(-1, 8), adf.leaf_corner_values()
    # Rim leaves (core/rims.py: the teapot's 28 sheet triangles have a rim) take the min with their shell term,
    # a lower bound of the distance beyond a convex vertex of the outline (tests/test_rims.py): at most the sample.
    rim = adf.leaf_rim_index >= 0
    assert rim.any() and np.all(got[rim] <= stored[rim] + 1e-5 * adf.finest_cell)
    assert np.allclose(got[~rim], stored[~rim], atol=1e-5 * adf.finest_cell)


@pytest.mark.parametrize(
    "levels, message",
    [([1] * 7, "cover"), ([2] * 9, "cover"), ([2] * 4 + [1] + [2] * 4 + [1] * 6, "misaligned"), ([4], "deeper")],
)
def test_invalid_octrees_are_rejected(levels, message):
    with pytest.raises(StorageError, match=message):
        ADF(np.zeros(3), 1.0, 2, "global", np.array(levels, np.uint8), np.zeros(27, np.float32))
