"""Mesh validation and documented repairs: every bad input gets a clear error."""

import numpy as np
import pytest

from adf_addon.core import Mesh, MeshError

TRI_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


def test_valid_tetrahedron_passes_untouched():
    m = Mesh.from_arrays(TRI_V, TET_F)
    assert m.faces.dtype == np.int64 and m.vertices.dtype == np.float64
    assert m.repairs == {"degenerate_faces": 0, "duplicate_faces": 0, "inverted_orientation": False}
    assert len(m.faces) == 4


@pytest.mark.parametrize(
    "vertices, faces, message",
    [
        (np.zeros((0, 3)), np.zeros((0, 3), int), "empty"),
        (TRI_V, np.zeros((0, 3), int), "empty"),
        (TRI_V[:, :2], TET_F, "shape"),
        (TRI_V, TET_F[:, :2], "triangles"),
        (TRI_V, np.array([[0, 1, 4]]), "outside"),
        (TRI_V, np.array([[0, -1, 2]]), "outside"),
        (TRI_V, np.array([[0.0, 1.5, 2.0]]), "integers"),
        (TRI_V, np.array([["a", "b", "c"]]), "integers"),
        (np.where(np.arange(12).reshape(4, 3) == 4, np.nan, TRI_V), TET_F, "NaN"),
        (np.where(np.arange(12).reshape(4, 3) == 4, np.inf, TRI_V), TET_F, "NaN"),
        (TRI_V, np.array([[0, 0, 1], [1, 2, 2]]), "zero area"),
        (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float), np.array([[0, 1, 2]]), "zero area"),
        ([["x", 0, 0]], [[0, 0, 0]], "numeric"),
    ],
)
def test_bad_meshes_raise_clear_errors(vertices, faces, message):
    with pytest.raises(MeshError, match=message):
        Mesh.from_arrays(vertices, faces)


def test_degenerate_and_duplicate_faces_are_repaired_and_counted():
    faces = np.vstack([TET_F, [[0, 0, 1]], [TET_F[1][[1, 2, 0]]], [TET_F[2]]])
    m = Mesh.from_arrays(TRI_V, faces)
    assert m.repairs == {"degenerate_faces": 1, "duplicate_faces": 2, "inverted_orientation": False}
    assert len(m.faces) == 4


def test_opposite_orientation_copies_are_kept():
    # Two sheets facing opposite ways cancel in the winding number: keep both.
    faces = np.array([[0, 1, 2], [0, 2, 1]])
    assert len(Mesh.from_arrays(TRI_V, faces).faces) == 2


def test_unreferenced_nonfinite_vertices_are_harmless():
    v = np.vstack([TRI_V, [[np.nan, 0, 0]]])
    m = Mesh.from_arrays(v, TET_F)
    assert np.allclose(m.bounds, [[0, 0, 0], [1, 1, 1]])


def test_file_errors(tmp_path):
    with pytest.raises(MeshError, match="not found"):
        Mesh.from_file(tmp_path / "missing.obj")
    bad = tmp_path / "x.xyz"
    bad.write_text("1 2 3")
    with pytest.raises(MeshError, match="unsupported"):
        Mesh.from_file(bad)
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    with pytest.raises(MeshError):
        Mesh.from_file(empty)


def test_real_mesh_files_load(real_meshes):
    for name, mesh in real_meshes.items():
        assert len(mesh.faces) > 900, name
        assert np.all(np.isfinite(mesh.vertices[mesh.faces]))
