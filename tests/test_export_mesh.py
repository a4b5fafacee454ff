"""ADF → mesh: watertight, manifold, outward, close to the input both ways, offset shells, errors."""

import numpy as np
import pytest
from export_adfs import demo_adf, real_adf, real_mesh

from adf_addon.core import ParameterError
from adf_addon.export.band import narrow_band
from adf_addon.export.mesh_check import check_mesh, non_manifold_vertices
from adf_addon.export.to_mesh import EmptyMeshError, adf_to_mesh, field_range
from benchmarks.outputs import metrics


def _closed(v, f):
    checks = check_mesh(v, f)
    assert checks["watertight"] and checks["winding_consistent"], checks
    assert checks["manifold"] and checks["non_manifold_vertices"] == 0, checks
    assert checks["outward"], checks
    return checks


def test_bunny_open_scan_gives_closed_mesh_close_to_the_input():
    """Issue figure: level-8 bunny, iso 0: watertight + manifold; >= 99.5% of input points within
    1.5 cells of the output; >= 98% of the output's area (caps apart) within 1.5 cells of the input."""
    adf, mesh = real_adf("stanford-bunny.obj", 8), real_mesh("stanford-bunny.obj")
    v, f = adf_to_mesh(adf, iso=0.0)
    _closed(v, f)
    r = metrics.compare((mesh.vertices, mesh.faces), (v, f), adf.finest_cell, n=60_000)
    assert r["in_to_out"]["within_1.5"] >= 0.995, r
    assert r["out_to_in"]["within_1.5"] >= 0.98, r
    assert 0.001 < r["out_to_in"]["cap_fraction"] < 0.1, r  # the holes in the base are capped


def test_spot_closed_and_close():
    adf, mesh = real_adf("spot.obj", 8), real_mesh("spot.obj")
    v, f = adf_to_mesh(adf)
    _closed(v, f)
    r = metrics.compare((mesh.vertices, mesh.faces), (v, f), adf.finest_cell, n=60_000)
    assert r["in_to_out"]["within_1.5"] >= 0.995 and r["out_to_in"]["within_1.5"] >= 0.98, r
    assert r["out_to_in"]["cap_fraction"] == 0.0, r  # Spot's UV seams are not holes


@pytest.mark.parametrize("cells", [2.0, -2.0])
def test_iso_gives_shells_at_that_distance(cells):
    mesh, adf = demo_adf("sphere", 6)
    h = adf.finest_cell
    v, f = adf_to_mesh(adf, iso=cells * h)
    _closed(v, f)
    radius = np.linalg.norm(v, axis=1)
    assert np.all(np.abs(radius - (1.0 + cells * h)) <= 0.5 * h), (radius.min(), radius.max(), h)
    outer = cells > 0
    _, base = demo_adf("sphere", 6)
    v0, _ = adf_to_mesh(base)
    assert (np.linalg.norm(v, axis=1).mean() > np.linalg.norm(v0, axis=1).mean()) == outer


def test_bunny_shells_two_cells_out_and_in():
    adf, mesh = real_adf("stanford-bunny.obj", 8), real_mesh("stanford-bunny.obj")
    h = adf.finest_cell
    for cells in (2.0, -2.0):
        v, f = adf_to_mesh(adf, iso=cells * h)
        _closed(v, f)
        r = metrics.shell_distance((mesh.vertices, mesh.faces), v, h, cells)
        assert r["within_0.5"] >= 0.99 and r["p50"] < 0.25, (cells, r)


def test_adaptivity_trades_triangles_for_distance():
    adf = real_adf("spot.obj", 8)
    counts = []
    for a in (0.0, 0.1, 0.5):
        v, f = adf_to_mesh(adf, adaptivity=a)
        _closed(v, f)
        counts.append(len(f))
    assert counts[0] > 5 * counts[1] > 5 * counts[2] / 2, counts


def test_mixed_level_leaves_do_not_crack():
    """A surface ADF has leaves of several levels along the band; the mesh is still closed,
    and so is the mesh of a crack-free (T-junction constrained) ADF."""
    adf = real_adf("spot.obj", 7)
    band = narrow_band(adf, 0.0, 3.0)
    assert len(np.unique(adf.leaf_level)) >= 4 and len(band) > 0
    _closed(*adf_to_mesh(adf, adaptivity=0.0))
    _closed(*adf_to_mesh(real_adf("spot.obj", 7, crack_free=True), adaptivity=0.0))


def test_far_from_origin_keeps_precision():
    mesh, adf = demo_adf("sphere", 6, offset=1.0e4)
    v, f = adf_to_mesh(adf)
    _closed(v, f)
    r = np.linalg.norm(v - 1.0e4, axis=1)
    assert np.all(np.abs(r - 1.0) < adf.finest_cell), (r.min(), r.max())


def test_band_values_are_the_stored_samples():
    adf = real_adf("spot.obj", 7)
    band = narrow_band(adf, 0.0, 3.0)
    from adf_addon.core import lattice

    far = np.abs(band.value) >= band.width  # kept only as ends of a sign change (none on a closed mesh)
    assert far.mean() < 0.01, far.mean()

    keys = lattice.sample_keys(band.ijk, adf.max_level)
    assert len(np.unique(keys)) == len(keys)  # each lattice point once
    pos = np.searchsorted(adf.sample_key, keys)
    hit = (pos < len(adf.sample_key)) & (adf.sample_key[np.minimum(pos, len(adf.sample_key) - 1)] == keys)
    assert hit.mean() > 0.3  # level-8 leaves' corners; the rest lie inside coarser leaves
    assert np.array_equal(band.value[hit], adf.sample_value[pos[hit]])


def test_iso_outside_the_range_is_a_clear_error():
    _, adf = demo_adf("sphere", 5)
    lo, hi = field_range(adf)
    for iso in (hi + 1.0, lo - 1.0, hi):
        with pytest.raises(EmptyMeshError, match="outside the field's range"):
            adf_to_mesh(adf, iso=iso)


@pytest.mark.parametrize("kwargs", [{"adaptivity": -0.1}, {"adaptivity": 1.5}, {"iso": float("nan")}])
def test_bad_options(kwargs):
    _, adf = demo_adf("sphere", 5)
    with pytest.raises(ParameterError):
        adf_to_mesh(adf, **kwargs)


def test_non_manifold_vertex_is_found():
    # Two tetrahedra sharing one vertex: every edge has two faces, the shared vertex two fans.
    tet = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])
    faces = np.concatenate([tet, np.where(tet == 0, 0, tet + 3)])
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1.0]])
    assert non_manifold_vertices(faces, len(v)) == 1
    checks = check_mesh(v, faces)
    assert checks["watertight"] and not checks["manifold"]


@pytest.mark.parametrize("kind", ["global", "boundary", "surface"])
@pytest.mark.parametrize("level", [2, 6])
def test_every_kind_and_coarse_levels_give_closed_meshes(kind, level):
    """At level 2 the band reaches past the cube (its 5% padding is a fraction of a cell): still closed."""
    from adf_addon.cli.demo_shapes import demo_mesh
    from adf_addon.core import BuildParams, build

    adf = build(demo_mesh("torus"), BuildParams(kind=kind, max_level=level))
    v, f = adf_to_mesh(adf)
    _closed(v, f)
    assert np.allclose(np.abs(np.hypot(np.hypot(v[:, 0], v[:, 1]) - 1.0, v[:, 2]) - 0.35), 0.0,
                       atol=1.5 * adf.finest_cell)


@pytest.mark.parametrize("shape", ["disc", "plate"])
def test_sheets_export_as_closed_one_voxel_shells(shape):
    """Sheet leaves hold a 0.05-cell shell for the tracer; exports mesh it at least one voxel thick
    (export/sheet_shell.py), so a sheet still becomes a closed, two-sided mesh covering it."""
    from adf_addon.core import BuildParams, build
    from adf_addon.export.mesh_check import signed_volume
    from benchmarks.sheets import scenes

    mesh = scenes.tilted_disc() if shape == "disc" else scenes.box_plate(tilted=True)
    adf = build(mesh, BuildParams(max_level=6))
    assert adf.sheet_count > 0 and adf.sheet_half < 0.1 * adf.finest_cell
    v, f = adf_to_mesh(adf)
    _closed(v, f)
    tri = v[f]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    sheet_area = mesh.area if shape == "disc" else 1.0  # the plate: one 1 x 1 face (it is thinner than a voxel)
    assert 1.8 * sheet_area < area < 2.4 * sheet_area, (area, sheet_area)  # both sides, rim rounded
    assert 0 < signed_volume(v, f) < 1.5 * adf.finest_cell * sheet_area  # about a voxel thick
    r = metrics.compare((mesh.vertices, mesh.faces), (v, f), adf.finest_cell, n=20_000)
    assert r["in_to_out"]["within_1.5"] >= 0.99, r
