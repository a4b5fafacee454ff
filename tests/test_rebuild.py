"""Incremental rebuilds (core/rebuild.py): every result is the full build of the edited mesh — the same leaves,
samples and sheet leaves — while only the cells the edit can reach are re-sampled."""

import numpy as np
import pytest
import trimesh
from conftest import shared_mesh_path

from adf_addon.core import BuildParams, Mesh, build, storage
from adf_addon.core.errors import ParameterError, StorageError
from adf_addon.core.rebuild import match_faces, mesh_diff, rebuild
from adf_addon.core.winding_bound import WindingBound
from benchmarks.rebuild.edits import dent, random_edit, size_of, split_face


def assert_same_adf(got, want):
    """The rebuild's ADF is the full build's: leaves, sample keys, float32 samples, sheet leaves and masks, rim
    leaves and their channels."""
    assert np.array_equal(got.leaf_level, want.leaf_level)
    assert np.array_equal(got.sample_key, want.sample_key)
    assert np.array_equal(got.sample_value, want.sample_value)
    assert np.array_equal(got.sheet_leaf, want.sheet_leaf) and np.array_equal(got.sheet_mask, want.sheet_mask)
    assert got.sheet_half == want.sheet_half
    for name in ("rim_leaf", "rim_value", "rim_code"):
        assert np.array_equal(getattr(got, name), getattr(want, name)), name
    assert (got.origin == want.origin).all() and got.size == want.size


def sphere_and_torus() -> Mesh:
    """Two closed parts side by side: one edit leaves the other part's cells untouched."""
    a = trimesh.creation.icosphere(subdivisions=3)
    b = trimesh.creation.torus(major_radius=0.5, minor_radius=0.2, major_sections=24, minor_sections=12)
    b.apply_translation((1.2, 0.0, 0.0))
    return Mesh.from_arrays(np.concatenate([a.vertices, b.vertices]),
                            np.concatenate([a.faces, b.faces + len(a.vertices)]))


@pytest.fixture(scope="module")
def bunny():
    return Mesh.from_file(shared_mesh_path("stanford-bunny.obj"))


def test_bunny_dent_is_the_full_build_and_resamples_a_few_cells(bunny):
    # The edit: the vertices within 5 % of the bunny's size from a point moved 1 % along their normals.
    params = BuildParams(kind="surface", max_level=7)
    previous = build(bunny, params, keep_source=True)
    size = size_of(bunny)
    edited = dent(bunny, bunny.vertices[len(bunny.vertices) // 3], 0.05 * size, 0.01 * size)
    assert np.array_equal(edited.bounds, bunny.bounds)
    got = rebuild(previous, edited)
    want = build(edited, params)
    assert_same_adf(got, want)
    facts = got.info["rebuild"]
    assert facts["incremental"] and facts["reason"] is None and facts["keeps_boundary"]
    assert facts["removed_faces"] == facts["added_faces"] > 0
    # Work, in exact queries (machine-independent): a small share of the full build's.
    assert facts["resampled_queries"] <= 0.05 * want.info["exact_queries"], (facts, want.info["exact_queries"])
    assert facts["reused_leaves"] >= 0.9 * want.leaf_count
    # The bunny's rim has sheet triangles: the classification was carried over, and the result keeps its source.
    assert got.info["sheets"]["faces"] == want.info["sheets"]["faces"] > 0
    assert got.source is not None and got.source.mesh is edited
    assert np.array_equal(got.source.exact_samples.astype(np.float32), got.sample_value)


@pytest.mark.parametrize("seed", [0, 1])
def test_fifty_random_local_edits_in_a_row_each_equal_a_full_build(seed):
    """Dents, moved vertices, added and deleted faces (holes open, free triangles appear), each rebuilt from the
    previous rebuild, each compared with a full build of the edited mesh."""
    rng = np.random.default_rng(seed)
    mesh = sphere_and_torus()
    params = BuildParams(kind="surface", max_level=5)
    previous = build(mesh, params, keep_source=True)
    kinds, incremental, resampled, full = [], 0, 0, 0
    for _ in range(50):
        kind, mesh = random_edit(mesh, rng)
        got = rebuild(previous, mesh)
        want = build(mesh, params)
        assert_same_adf(got, want)
        kinds.append(kind)
        facts = got.info["rebuild"]
        if facts["incremental"]:
            incremental += 1
            resampled += facts["resampled_queries"]
            full += want.info["exact_queries"]
        else:
            assert facts["reason"].startswith("the edit moved the mesh's bounding box"), facts
        previous = got
    assert set(kinds) == {"dent", "move_vertex", "split_face", "add_triangle", "delete_face"}
    assert incremental >= 40  # the rest moved the bounding box (an edit at the mesh's extreme)
    assert resampled <= 0.25 * full, (resampled, full)


def test_open_mesh_edits_that_change_the_boundary_stay_exact_and_local():
    # A hemisphere: its rim is a hole; deleting faces near and far from it, and adding free triangles.
    sphere = trimesh.creation.icosphere(subdivisions=3)
    keep = sphere.triangles_center[:, 2] > -0.3
    mesh = Mesh.from_arrays(sphere.vertices, sphere.faces[keep])
    rims = WindingBound(mesh.vertices, mesh.faces).rims
    assert rims.count == 1 and rims.areas[0] > 0 and rims.radii[0] > 0.5
    assert rims.integer_distance_bound(np.array([[0.0, 0.0, 40.0]]), 0.0, 0.0)[0] < 1e-3  # far: w nearly whole
    params = BuildParams(kind="surface", max_level=5)
    previous = build(mesh, params, keep_source=True)
    rng = np.random.default_rng(7)
    for kind in ("delete_face", "add_triangle", "delete_face", "dent", "add_triangle"):
        _, mesh = random_edit(mesh, rng, kind)
        got = rebuild(previous, mesh)
        assert_same_adf(got, build(mesh, params))
        previous = got


def test_sheets_near_and_far_from_the_edit():
    # A closed sphere and an open square sheet beside it: dent the sphere, then move a vertex of the sheet.
    sphere = trimesh.creation.icosphere(subdivisions=3)
    sheet = trimesh.creation.box(extents=(1.0, 1.0, 0.0))
    grid = trimesh.Trimesh(*trimesh.remesh.subdivide_to_size(sheet.vertices, sheet.faces[sheet.face_normals[:, 2] > 0],
                                                             max_edge=0.2))
    grid.apply_transform(trimesh.transformations.rotation_matrix(0.3, (1.0, 0.4, 0.0)))
    grid.apply_translation((1.8, 0.0, 0.0137))  # off the lattice planes: the sheet gets sheet leaves
    mesh = Mesh.from_arrays(np.concatenate([sphere.vertices, grid.vertices]),
                            np.concatenate([sphere.faces, grid.faces + len(sphere.vertices)]))
    params = BuildParams(kind="surface", max_level=6)
    previous = build(mesh, params, keep_source=True)
    assert previous.sheet_count > 0
    edited = dent(mesh, np.array([0.0, -0.6, 0.8]), 0.3, 0.05)  # away from the bounding box's extremes
    got = rebuild(previous, edited)
    assert got.info["rebuild"]["incremental"]
    assert_same_adf(got, build(edited, params))
    v = int(len(sphere.vertices) + np.argmin(np.linalg.norm(grid.vertices - (1.8, 0.0, 0.0137), axis=1)))
    moved = Mesh.from_arrays(edited.vertices + np.where(np.arange(len(edited.vertices))[:, None] == v,
                                                        [0.0, 0.0, 0.05], 0.0), edited.faces)
    again = rebuild(got, moved)
    assert again.info["rebuild"]["incremental"]
    assert_same_adf(again, build(moved, params))
    # A corner of the sheet moved within its plane: the outline changes, so do the rim leaves (core/rims.py).
    assert again.rim_count > 0
    corner = int(len(sphere.vertices) + np.argmax(np.linalg.norm(grid.vertices - grid.vertices.mean(axis=0), axis=1)))
    outward = moved.vertices[corner] - grid.vertices.mean(axis=0)
    shifted = Mesh.from_arrays(moved.vertices + np.where(np.arange(len(moved.vertices))[:, None] == corner,
                                                         0.04 * outward / np.linalg.norm(outward), 0.0), moved.faces)
    third = rebuild(again, shifted)
    assert third.info["rebuild"]["incremental"]
    want = build(shifted, params)
    assert not np.array_equal(want.rim_value, again.rim_value)
    assert_same_adf(third, want)


@pytest.mark.parametrize("kind", ["global", "boundary"])
def test_other_kinds(kind):
    mesh = sphere_and_torus()
    params = BuildParams(kind=kind, max_level=5)
    previous = build(mesh, params, keep_source=True)
    edited = split_face(mesh, 10, 0.05)
    got = rebuild(previous, edited)
    assert got.info["rebuild"]["incremental"]
    assert_same_adf(got, build(edited, params))


def test_an_unchanged_mesh_reuses_everything():
    mesh = sphere_and_torus()
    previous = build(mesh, BuildParams(max_level=5), keep_source=True)
    same = Mesh.from_arrays(mesh.vertices[::-1].copy(), (len(mesh.vertices) - 1 - mesh.faces))  # renumbered only
    assert (match_faces(mesh, same) >= 0).all() and mesh_diff(mesh, same).changed == 0
    got = rebuild(previous, same)
    assert_same_adf(got, previous)
    # Only the root's 8 corners are queried (every build starts there); the whole octree is the previous one.
    assert got.info["rebuild"]["resampled_queries"] == 8 and got.info["rebuild"]["reused_leaves"] == previous.leaf_count


def test_full_build_when_it_cannot_reuse_and_it_says_why():
    mesh = sphere_and_torus()
    previous = build(mesh, BuildParams(max_level=5), keep_source=True)
    grown = Mesh.from_arrays(mesh.vertices * 1.01, mesh.faces)  # the bounding box moves
    got = rebuild(previous, grown)
    assert not got.info["rebuild"]["incremental"] and "bounding box" in got.info["rebuild"]["reason"]
    assert_same_adf(got, build(grown, BuildParams(max_level=5)))
    assert got.source is not None  # the next edit can be incremental again
    crack_free = build(mesh, BuildParams(max_level=5, crack_free=True), keep_source=True)
    assert crack_free.source is None  # its samples are constrained: nothing to reuse
    got = rebuild(crack_free, split_face(mesh, 3, 0.01), previous_mesh=mesh)
    assert "crack-free" in got.info["rebuild"]["reason"]


def test_a_previous_adf_without_its_source_is_refused_clearly():
    mesh = sphere_and_torus()
    previous = build(mesh, BuildParams(max_level=4))
    assert previous.source is None
    with pytest.raises(ParameterError, match="keep_source"):
        rebuild(previous, mesh)
    other = Mesh.from_arrays(mesh.vertices + 0.5, mesh.faces)
    got = rebuild(previous, mesh, previous_mesh=other)  # not the mesh it was built from
    assert "not built from the previous mesh" in got.info["rebuild"]["reason"]


def test_the_source_survives_a_file_and_a_damaged_one_is_refused(tmp_path):
    mesh = sphere_and_torus()
    previous = build(mesh, BuildParams(max_level=5), keep_source=True)
    path = tmp_path / "with-source.npz"
    storage.save(previous, path)
    loaded = storage.load(path)
    assert np.array_equal(loaded.source.mesh.faces, mesh.faces)
    assert np.array_equal(loaded.source.exact_samples, previous.source.exact_samples)
    edited = split_face(mesh, 5, 0.02)
    assert_same_adf(rebuild(loaded, edited), build(edited, BuildParams(max_level=5)))
    plain = build(mesh, BuildParams(max_level=5))
    storage.save(plain, tmp_path / "plain.npz")
    assert storage.load(tmp_path / "plain.npz").source is None
    arrays = dict(np.load(path))
    arrays["source_exact"] = arrays["source_exact"] + 1e-3  # belongs to another ADF
    with pytest.raises(StorageError, match="source_exact"):
        storage.from_arrays(arrays)
    del arrays["source_faces"]
    with pytest.raises(StorageError, match="come together"):
        storage.from_arrays(arrays)


def test_cli_build_keep_source_then_rebuild(tmp_path):
    import json
    import subprocess
    import sys

    from conftest import ROOT

    mesh = sphere_and_torus()
    edited = dent(mesh, mesh.vertices[40], 0.2, 0.03)
    for name, m in (("before.obj", mesh), ("after.obj", edited)):
        trimesh.Trimesh(m.vertices, m.faces, process=False).export(tmp_path / name)

    def cli(*argv):
        return subprocess.run([sys.executable, "-m", "adf_addon", *argv], cwd=ROOT, capture_output=True, text=True,
                              timeout=300)

    done = cli("build", str(tmp_path / "before.obj"), "-o", str(tmp_path / "before.npz"), "--max-level", "5",
               "--keep-source", "--error-points", "0", "--json")
    assert done.returncode == 0, done.stderr
    done = cli("rebuild", str(tmp_path / "before.npz"), str(tmp_path / "after.obj"), "-o", str(tmp_path / "after.npz"),
               "--json")
    assert done.returncode == 0, done.stderr
    stats = json.loads(done.stdout)
    assert stats["rebuild"]["incremental"] and stats["seconds"] > 0 and 0 < stats["cells_resampled"]
    assert stats["cells_resampled"] == stats["rebuild"]["resampled_queries"]
    after = storage.load(tmp_path / "after.npz")
    assert after.source is not None
    assert_same_adf(after, build(Mesh.from_file(tmp_path / "after.obj"), BuildParams(max_level=5)))
    done = cli("build", str(tmp_path / "before.obj"), "-o", str(tmp_path / "plain.npz"), "--max-level", "4",
               "--error-points", "0")
    assert done.returncode == 0, done.stderr
    done = cli("rebuild", str(tmp_path / "plain.npz"), str(tmp_path / "after.obj"), "-o", str(tmp_path / "x.npz"))
    assert done.returncode == 2 and "--keep-source" in done.stderr and not (tmp_path / "x.npz").exists()
