"""Rim leaves (core/rims.py): a sheet's outline held where the mesh's is, in the field, the tracer and exports."""

import numpy as np
import pytest

from adf_addon.core import lattice, rims, storage
from adf_addon.core.build import build
from adf_addon.core.distance import SignedDistance
from adf_addon.core.errors import StorageError
from adf_addon.core.mesh import Mesh
from adf_addon.core.params import BuildParams
from adf_addon.core.sampling import rim_outline, sample, trilinear_weights
from adf_addon.core.sheets import field_of
from benchmarks.sheets import outlines, scenes


@pytest.fixture(scope="module")
def strip():
    mesh = outlines.strip()
    distance = SignedDistance(mesh)
    return mesh, distance, build(mesh, BuildParams(kind="surface", max_level=6), distance=distance)


@pytest.fixture(scope="module")
def star():
    mesh = outlines.star()
    distance = SignedDistance(mesh)
    return mesh, distance, build(mesh, BuildParams(kind="surface", max_level=6), distance=distance)


def _rim_points(adf, rng, count=4000):
    """Random points in the rim leaves (mesh space) and their leaves."""
    leaf = rng.choice(adf.rim_leaf, size=count)
    span = adf.finest_cell * np.left_shift(1, adf.max_level - adf.leaf_level[leaf].astype(np.int64))
    lo = adf.origin + adf.leaf_coord[leaf] * span[:, None]
    return lo + rng.random((count, 3)) * span[:, None], leaf


def test_rim_edges_are_the_sheets_boundary_not_a_junction():
    # Two triangles of a square (a sheet) and one more triangle sharing its edge 1-2 (not a sheet).
    faces = np.array([[0, 1, 2], [0, 2, 3], [1, 4, 2]])
    sheet = np.array([True, True, False])
    edges, owner = rims.rim_edges(faces, sheet)
    found = {tuple(e) for e in edges.tolist()}
    # The square's outline is 0-1, 2-3, 0-3 and 1-2; 1-2 is shared with the solid's triangle: a junction.
    assert found == {(0, 1), (2, 3), (0, 3)}, found
    assert set(owner.tolist()) <= {0, 1}
    assert rims.rim_edges(faces, np.zeros(3, bool))[0].shape == (0, 2)


def test_straight_rims_are_exact_and_the_field_is_closer_than_the_plain_one(strip):
    """Beside a straight rim x and e are linear, so the shell is the exact distance to the half-plane's shell. Near
    the strip's short ends (both long edges within reach: the exact in-plane distance interpolated) it may exceed
    the exact field by the interpolation's convexity, but never by more than the plain leaf would."""
    from adf_addon.core.adf import ADF

    mesh, distance, adf = strip
    assert adf.rim_count > 0 and adf.sheet_count == 0  # z = 0: a lattice plane, the interior is plain
    exact_field = field_of(adf, distance)
    p, _ = _rim_points(adf, np.random.default_rng(1))
    got, exact = sample(adf, p), exact_field.signed(p)
    h = adf.finest_cell
    plain = sample(ADF(adf.origin, adf.size, adf.max_level, adf.kind, adf.leaf_level, adf.sample_value), p)
    assert np.all(got - exact <= np.maximum(plain - exact, 0.0) + 1e-6 * adf.size)
    near = np.abs(exact) < h
    assert np.sqrt(np.mean((got - exact)[near] ** 2)) < 0.2 * np.sqrt(np.mean((plain - exact)[near] ** 2))
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    # Away from the four corners (by 3 cells), beside the long edges: exact to float32.
    away = (p[:, 0] > lo[0] + 3 * h) & (p[:, 0] < hi[0] - 3 * h)
    assert away.sum() > 1000
    np.testing.assert_allclose(got[away], exact[away], atol=2e-6 * adf.size)


def test_the_outline_channel_places_the_rim_exactly_at_straight_edges_and_corners(star):
    """On the sheet's plane the interpolated outline channel changes sign where the outline is: at any point of the
    plane in a rim leaf, its sign is the polygon's inside / outside, except within float32 of the outline (the
    star's convex tips and concave notches included: max / min of the two lines)."""
    mesh, _, adf = star
    rng = np.random.default_rng(2)
    p, leaf = _rim_points(adf, rng, 20000)
    p[:, 2] = 0.0
    leaf_now = np.searchsorted(adf.leaf_start, lattice.morton_encode(np.minimum(
        np.floor((p - adf.origin) / adf.finest_cell).astype(np.int64), (1 << adf.max_level) - 1)), side="right") - 1
    row = adf.leaf_rim_index[leaf_now]
    p, leaf_now, row = p[row >= 0], leaf_now[row >= 0], row[row >= 0]
    span = adf.finest_cell * np.left_shift(1, adf.max_level - adf.leaf_level[leaf_now].astype(np.int64))
    t = (p - adf.origin - adf.leaf_coord[leaf_now] * span[:, None]) / span[:, None]
    w = trilinear_weights(t)
    v = adf.rim_value[row].astype(np.float64)
    e = rim_outline(np.einsum("nc,nc->n", w, v[:, 8:16]), np.einsum("nc,nc->n", w, v[:, 16:]),
                    adf.rim_code[row].astype(np.int64))
    inside = _inside_polygon(p[:, :2], _star_outline())
    near = outlines.distance_to_segments(p, outlines.boundary_edges(mesh)) < 1e-5 * adf.size
    assert len(p) > 5000 and np.all((e <= 0)[~near] == inside[~near])
    assert (adf.rim_code & rims.CONCAVE).any() and ((adf.rim_code & rims.CONCAVE) == 0).any()


def _star_outline(points=5, outer=1.0, inner=0.4):
    angle = np.pi / 2 + np.arange(2 * points) * np.pi / points
    radius = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])


def _inside_polygon(p, poly):
    """(N,) bool even-odd test of 2-D points in a closed polygon."""
    x, y = p[:, 0:1], p[:, 1:2]
    a, b = poly, np.roll(poly, -1, axis=0)
    cross = ((a[:, 1] > y) != (b[:, 1] > y)) & (x < (b[:, 0] - a[:, 0]) * (y - a[:, 1]) / (b[:, 1] - a[:, 1]) + a[:, 0])
    return (cross.sum(axis=1) % 2) == 1


def test_cells_holding_a_rim_reach_their_ceiling(star):
    """The builder's rim rule: every leaf that holds a boundary edge is at the max level (19 test points can miss
    a narrow arm of a sheet in a coarse cell; before the rule a level-3 leaf lost part of a notch)."""
    mesh, _, adf = star
    reach = rims.rim_reach(field_of(adf, SignedDistance(mesh)))
    span = adf.finest_cell * np.left_shift(1, adf.max_level - adf.leaf_level.astype(np.int64))
    lo = adf.origin + adf.leaf_coord * span[:, None]
    holding = reach.near_boxes(lo, span.astype(np.float64), 0.5 * field_of(adf, SignedDistance(mesh)).thickness)
    assert holding.sum() > 100 and np.all(adf.leaf_level[holding] == adf.max_level)


def test_closed_meshes_have_no_rims_and_mixed_rims_keep_the_solid():
    sphere = Mesh.from_arrays(*_icosphere())
    adf = build(sphere, BuildParams(max_level=5))
    assert adf.rim_count == 0 and "rim_leaf" not in adf.stored_arrays()
    mixed = scenes.sphere_with_sheet()
    adf = build(mixed, BuildParams(max_level=6))
    assert adf.rim_count > 0
    # Rim leaves that a closed part reaches keep the plain term: a point inside the sphere stays inside.
    is_mixed = (adf.rim_code & rims.MIXED) != 0
    assert is_mixed.any() and (~is_mixed).any()
    p, _ = _rim_points(adf, np.random.default_rng(3))
    exact = field_of(adf, SignedDistance(mixed)).signed(p)
    got = sample(adf, p)
    deep = exact < -2 * adf.finest_cell
    assert deep.any() and np.all(got[deep] < 0)


def _icosphere():
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    return np.asarray(s.vertices), np.asarray(s.faces)


def test_rim_leaves_round_trip_and_damage_is_refused(star, tmp_path):
    _, _, adf = star
    path = tmp_path / "star.npz"
    storage.save(adf, path)
    back = storage.load(path)
    for name in ("rim_leaf", "rim_value", "rim_code"):
        assert np.array_equal(getattr(back, name), getattr(adf, name)), name
    probe = np.random.default_rng(4).uniform(-1, 1, size=(2000, 3)) * [1, 1, 0.05]
    assert np.array_equal(sample(back, probe), sample(adf, probe))
    arrays = dict(np.load(path, allow_pickle=False))
    for damage, message in (
        (lambda a: a.pop("rim_code"), "come together"),
        (lambda a: a.update(rim_value=a["rim_value"][:-1]), r"rim_value must be"),
        (lambda a: a.update(rim_code=np.full_like(a["rim_code"], 9)), "rim_code"),
        (lambda a: a.update(rim_leaf=a["rim_leaf"][::-1].copy()), "ascending"),
        (lambda a: a.update(rim_value=np.where(np.arange(24) == 3, np.nan, a["rim_value"]).astype(np.float32)),
         "NaN"),
    ):
        bad = dict(arrays)
        damage(bad)
        with pytest.raises(StorageError, match=message):
            storage.from_arrays(bad)


def test_gpu_model_reads_rim_leaves_as_the_cpu_does_in_every_layout(star):
    """The packed rim records (adf_sheet_masks after the side masks) give the CPU oracle's field and gradient."""
    from adf_addon.core.sampling import gradient
    from adf_addon.gpu import query_model
    from adf_addon.gpu.pack import pack

    _, _, adf = star
    p, _ = _rim_points(adf, np.random.default_rng(5), 3000)
    u = (p - adf.origin) / adf.size
    want, want_g = sample(adf, p), gradient(adf, p)
    for layout in ("hash", "grid", "brick"):
        pk = pack(adf, layout=layout)
        assert pk.uniforms["adf_rim_base"] > pk.uniforms["adf_sheet_table"] > 0, layout
        d, res = query_model.distance(pk, u, 1, adf.size)
        assert np.count_nonzero(query_model.sheet_masks(pk, res.leaf) >= 256) == len(p), layout
        np.testing.assert_allclose(d, want, atol=5e-6 * adf.size, err_msg=layout)
        g, _ = query_model.gradient(pk, u, 1, adf.size)
        np.testing.assert_allclose(g, want_g, atol=2e-3, err_msg=layout)


@pytest.mark.gl
def test_glsl_reads_rim_leaves_as_the_cpu_does(star):
    from adf_addon.gl.gpu_sample import GPUSampler

    _, _, adf = star
    p, _ = _rim_points(adf, np.random.default_rng(6), 3000)
    for layout in ("hash", "brick"):
        d, _ = GPUSampler(adf, layout=layout).sample(p)
        np.testing.assert_allclose(d, sample(adf, p), atol=5e-6 * adf.size, err_msg=layout)


def test_exports_keep_the_outline_within_half_a_voxel(star):
    """ADF to Mesh: every exported vertex about half a voxel from the sheet at most (not grown beyond its outline),
    and every point of the outline within half a voxel of the export (not eroded into it: 1.1 voxels before rim
    leaves at level 8)."""
    from adf_addon.export.to_mesh import adf_to_mesh

    mesh, _, adf = star
    h = adf.finest_cell
    v, f = adf_to_mesh(adf, adaptivity=0.0)
    to_sheet = SignedDistance(mesh).unsigned(v)
    edges = outlines.boundary_edges(mesh)
    s = np.linspace(0.0, 1.0, 30)[:, None, None]
    outline = (edges[None, :, 0] * (1 - s) + edges[None, :, 1] * s).reshape(-1, 3)
    to_export = SignedDistance(Mesh.from_arrays(v, f)).unsigned(outline)
    # The shell is half a voxel thick each side; the mesher's vertices overshoot it a little at the tips (0.52).
    assert to_sheet.max() <= 0.55 * h, to_sheet.max() / h
    assert to_export.max() <= 0.5 * h, to_export.max() / h
