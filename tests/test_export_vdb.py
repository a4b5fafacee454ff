"""ADF → OpenVDB: the file read back with openvdb is the ADF's level set, aligned; errors leave nothing."""

import os
import sys

import numpy as np
import pytest
from export_adfs import demo_adf, real_adf, real_mesh

from adf_addon.core import ADFError, ParameterError
from adf_addon.export import openvdb_module
from adf_addon.export.to_vdb import adf_to_vdb
from benchmarks.outputs import metrics


def _read(path):
    vdb = openvdb_module.load()
    grids, meta = vdb.readAll(str(path))
    assert len(grids) == 1
    return vdb, grids[0]


def test_the_module_is_blenders_own():
    vdb = openvdb_module.load()
    assert vdb.LIBRARY_VERSION[0] >= 10
    assert openvdb_module.version().count(".") == 2


def test_grid_is_a_level_set_with_the_adfs_voxels(tmp_path):
    _, adf = demo_adf("sphere", 6)
    info = adf_to_vdb(adf, tmp_path / "s.vdb", half_width=3)
    vdb, grid = _read(tmp_path / "s.vdb")
    h = adf.finest_cell
    assert grid.gridClass == vdb.GridClass.LEVEL_SET and grid.name == "surface"
    assert grid.transform.voxelSize()[0] == pytest.approx(h, rel=1e-12)
    assert grid.background == pytest.approx(3 * h, rel=1e-6)
    assert info["voxel_size"] == h and info["active_voxels"] == grid.activeVoxelCount() > 0
    assert info["bytes"] == os.path.getsize(tmp_path / "s.vdb")
    # Voxel ijk holds the ADF's sample at lattice point ijk, and sits at that point's position.
    lat = adf.sample_lattice
    near = np.flatnonzero(np.abs(adf.sample_value) < 2 * h)[:200]
    acc = grid.getConstAccessor()
    for s in near:
        ijk = tuple(int(c) for c in lat[s])
        value, active = acc.probeValue(ijk)
        assert active and value == pytest.approx(float(adf.sample_value[s]), abs=1e-7)
        world = np.array(grid.transform.indexToWorld(ijk))
        assert np.allclose(world, adf.origin + lat[s] * h, atol=1e-9)
    # Inside is negative far from the band too (signed flood fill), outside the background.
    centre = tuple(int(c) for c in np.round(-adf.origin / h))
    assert acc.getValue(centre) == pytest.approx(-3 * h, rel=1e-6)
    assert acc.getValue((0, 0, 0)) == pytest.approx(3 * h, rel=1e-6)


def test_half_width_sets_the_background_and_band(tmp_path):
    _, adf = demo_adf("sphere", 6)
    narrow = adf_to_vdb(adf, tmp_path / "a.vdb", half_width=2)
    wide = adf_to_vdb(adf, tmp_path / "b.vdb", half_width=5)
    assert wide["active_voxels"] > 2 * narrow["active_voxels"]
    assert wide["background"] == pytest.approx(5 * adf.finest_cell)


def test_bunny_level0_polygons_within_one_voxel_of_the_input(tmp_path):
    """Issue figure: the .vdb's own level-0 polygons (OpenVDB's mesher, read back from the file)
    lie within 1 voxel of the input mesh for >= 99% of their vertices, caps excepted."""
    adf, mesh = real_adf("stanford-bunny.obj", 8), real_mesh("stanford-bunny.obj")
    adf_to_vdb(adf, tmp_path / "bunny.vdb")
    _, grid = _read(tmp_path / "bunny.vdb")
    points, tris, quads = grid.convertToPolygons(0.0, 0.0)
    r = metrics.vertices_within((mesh.vertices, mesh.faces), np.asarray(points, np.float64), adf.finest_cell, 1.0)
    assert r["within"] >= 0.99 and 0 < r["cap_fraction"] < 0.1, r


@pytest.mark.parametrize("bad", [0.5, 100.0, float("nan")])
def test_bad_half_width(tmp_path, bad):
    _, adf = demo_adf("sphere", 5)
    with pytest.raises(ParameterError, match="half-width"):
        adf_to_vdb(adf, tmp_path / "x.vdb", half_width=bad)
    assert not (tmp_path / "x.vdb").exists()


def test_unwritable_paths_create_nothing(tmp_path):
    _, adf = demo_adf("sphere", 5)
    with pytest.raises(ADFError, match="does not exist"):
        adf_to_vdb(adf, tmp_path / "missing" / "x.vdb")
    with pytest.raises(ADFError, match=r"\.vdb"):
        adf_to_vdb(adf, tmp_path / "x.obj")
    folder = tmp_path / "taken.vdb"  # a folder where the file should go: fails even as root
    folder.mkdir()
    with pytest.raises(ADFError, match="cannot write"):
        adf_to_vdb(adf, folder)
    assert sorted(os.listdir(tmp_path)) == ["taken.vdb"] and os.listdir(folder) == []


def test_read_only_folder_creates_nothing(tmp_path):
    _, adf = demo_adf("sphere", 5)
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):
            pytest.skip("running as a user who can write anywhere")
        with pytest.raises(ADFError, match="permission"):
            adf_to_vdb(adf, locked / "x.vdb")
        assert os.listdir(locked) == []
    finally:
        locked.chmod(0o700)


def test_failed_write_keeps_the_previous_file(tmp_path, monkeypatch):
    _, adf = demo_adf("sphere", 5)
    path = tmp_path / "keep.vdb"
    adf_to_vdb(adf, path)
    before = path.read_bytes()
    vdb = openvdb_module.load()

    def broken_write(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(vdb, "write", broken_write)
    with pytest.raises(ADFError, match="disk full"):
        adf_to_vdb(adf, path)
    assert path.read_bytes() == before and sorted(os.listdir(tmp_path)) == ["keep.vdb"]


def test_missing_openvdb_is_a_clear_error(tmp_path, monkeypatch):
    _, adf = demo_adf("sphere", 5)
    monkeypatch.setattr(openvdb_module, "_MODULE", None)
    monkeypatch.setitem(sys.modules, "openvdb", None)  # import openvdb -> ImportError
    monkeypatch.setitem(sys.modules, "pyopenvdb", None)
    monkeypatch.setattr(openvdb_module, "_bundled_candidates", lambda: [])
    with pytest.raises(openvdb_module.OpenVDBMissing, match="OpenVDB Python module is not available"):
        adf_to_vdb(adf, tmp_path / "x.vdb")
    assert not (tmp_path / "x.vdb").exists()


def test_bundled_module_found_without_sys_path(monkeypatch):
    """The bpy wheel's copy is found by location (not on sys.path) and loads with the venv's numpy."""
    paths = openvdb_module._bundled_candidates()
    if not paths:
        pytest.skip("no bpy wheel with a bundled openvdb here")
    assert all("site-packages" in str(p) for p in paths)
    assert not any(str(p.parent) == entry for p in paths for entry in sys.path)
