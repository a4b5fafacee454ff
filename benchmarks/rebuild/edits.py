"""Local mesh edits for the incremental-rebuild tests and benchmark: each returns a new validated Mesh.

The kinds a user makes in edit mode or sculpt mode, on vertex and face arrays:

* :func:`dent`: the vertices within ``radius`` of a point moved ``depth`` along their normals (inward for
  a positive depth; the issue's "local dent");
* :func:`move_vertex`: one vertex moved by a vector;
* :func:`split_face`: one triangle replaced by three around a new vertex lifted off its centroid (faces
  added, the mesh's boundary kept);
* :func:`add_triangle`: a small free triangle next to the surface (faces added, the boundary grows);
* :func:`delete_face`: one triangle removed (a hole opens: the boundary grows).

:func:`random_edit` draws one of them at a random place, sized relative to the mesh.
"""

from __future__ import annotations

import numpy as np

from adf_addon.core import Mesh


def _normals(mesh: Mesh) -> np.ndarray:
    """(V, 3) area-weighted unit vertex normals."""
    v, f = mesh.vertices, mesh.faces
    face_n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], face_n)
    return n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]


def size_of(mesh: Mesh) -> float:
    """The largest extent of the mesh's bounding box."""
    lo, hi = mesh.bounds
    return float((hi - lo).max())


def dent(mesh: Mesh, centre: np.ndarray, radius: float, depth: float) -> Mesh:
    """Vertices within ``radius`` of ``centre`` moved ``depth`` against their normals (a dent when > 0)."""
    v = mesh.vertices.copy()
    near = np.linalg.norm(v - centre, axis=1) < radius
    v[near] -= depth * _normals(mesh)[near]
    return Mesh.from_arrays(v, mesh.faces)


def move_vertex(mesh: Mesh, index: int, offset: np.ndarray) -> Mesh:
    v = mesh.vertices.copy()
    v[index] += offset
    return Mesh.from_arrays(v, mesh.faces)


def split_face(mesh: Mesh, face: int, lift: float) -> Mesh:
    """Triangle ``face`` replaced by three around its centroid lifted ``lift`` along its normal."""
    v, f = mesh.vertices, mesh.faces
    a, b, c = f[face]
    n = np.cross(v[b] - v[a], v[c] - v[a])
    centre = v[[a, b, c]].mean(axis=0) + lift * n / max(np.linalg.norm(n), 1e-300)
    m = len(v)
    faces = np.concatenate([np.delete(f, face, axis=0), [[a, b, m], [b, c, m], [c, a, m]]])
    return Mesh.from_arrays(np.concatenate([v, centre[None]]), faces)


def add_triangle(mesh: Mesh, vertex: int, size: float, rng: np.random.Generator) -> Mesh:
    """A free triangle of edge about ``size`` next to ``vertex``, off the surface along its normal."""
    v = mesh.vertices
    base = v[vertex] + 0.5 * size * _normals(mesh)[vertex]
    corners = base + size * rng.normal(size=(3, 3)) / np.sqrt(3.0)
    m = len(v)
    return Mesh.from_arrays(np.concatenate([v, corners]), np.concatenate([mesh.faces, [[m, m + 1, m + 2]]]))


def delete_face(mesh: Mesh, face: int) -> Mesh:
    return Mesh.from_arrays(mesh.vertices, np.delete(mesh.faces, face, axis=0))


KINDS = ("dent", "move_vertex", "split_face", "add_triangle", "delete_face")


def random_edit(mesh: Mesh, rng: np.random.Generator, kind: str | None = None) -> tuple[str, Mesh]:
    """``(kind, edited mesh)``: one local edit of a random kind (or ``kind``) at a random place."""
    kind = kind or str(rng.choice(KINDS))
    size = size_of(mesh)
    vertex = int(rng.choice(np.unique(mesh.faces)))
    face = int(rng.integers(len(mesh.faces)))
    if kind == "dent":
        edited = dent(mesh, mesh.vertices[vertex], rng.uniform(0.03, 0.08) * size, rng.uniform(-0.02, 0.02) * size)
    elif kind == "move_vertex":
        edited = move_vertex(mesh, vertex, rng.normal(size=3) * 0.01 * size)
    elif kind == "split_face":
        edited = split_face(mesh, face, rng.uniform(-0.01, 0.01) * size)
    elif kind == "add_triangle":
        edited = add_triangle(mesh, vertex, 0.02 * size, rng)
    elif kind == "delete_face":
        edited = delete_face(mesh, face)
    else:
        raise ValueError(f"unknown edit {kind!r}: one of {', '.join(KINDS)}")
    return kind, edited
