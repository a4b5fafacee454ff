"""Is a triangle mesh watertight, manifold and consistently oriented? (trimesh + numpy)

``watertight``: every edge is shared by exactly two faces (trimesh's test);
``winding_consistent``: those two faces traverse it in opposite directions;
``manifold``: watertight and every vertex's faces form a single fan (two
sheets touching at one vertex would pass the edge test but are not a
2-manifold); ``outward``: the enclosed volume is positive (normals point out).
"""

from __future__ import annotations

import numpy as np

from ..core.components import connected_labels


def non_manifold_vertices(faces: np.ndarray, n_vertices: int) -> int:
    """Number of vertices whose incident faces split into more than one edge-connected fan.

    Each face corner ``(face, vertex)`` is a node; corners of the same vertex in two faces
    that share an edge through it are joined. A manifold vertex has one component.
    """
    import trimesh

    faces = np.asarray(faces, dtype=np.int64)
    mesh = trimesh.Trimesh(np.zeros((n_vertices, 3)), faces, process=False, validate=False)
    pairs = mesh.face_adjacency  # (E, 2) faces sharing an edge
    edge = mesh.face_adjacency_edges  # (E, 2) that edge's vertices
    rows, cols = [], []
    for k in range(2):
        v = edge[:, k]
        ca = pairs[:, 0] * 3 + np.argmax(faces[pairs[:, 0]] == v[:, None], axis=1)
        cb = pairs[:, 1] * 3 + np.argmax(faces[pairs[:, 1]] == v[:, None], axis=1)
        rows.append(ca)
        cols.append(cb)
    label = connected_labels(3 * len(faces), np.concatenate(rows), np.concatenate(cols))
    vertex_of_corner = faces.ravel()
    fans = np.unique(np.stack([vertex_of_corner, label], axis=1), axis=0)
    return int(np.count_nonzero(np.bincount(fans[:, 0], minlength=n_vertices) > 1))


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Enclosed volume (> 0 when the faces wind counter-clockwise seen from outside)."""
    v = vertices - vertices.mean(axis=0)  # relative to a near point: no cancellation far from the origin
    a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def check_mesh(vertices: np.ndarray, faces: np.ndarray) -> dict:
    """``{"watertight", "winding_consistent", "manifold", "non_manifold_vertices", "outward",
    "volume", "components"}`` of the mesh (vertices (V, 3) float, faces (F, 3) int)."""
    import trimesh

    mesh = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=False,
                           validate=False)
    watertight = bool(mesh.is_watertight)
    consistent = bool(mesh.is_winding_consistent)
    bad_vertices = non_manifold_vertices(mesh.faces, len(mesh.vertices)) if watertight else None
    volume = signed_volume(mesh.vertices, mesh.faces) if watertight and consistent else None
    return {
        "watertight": watertight,
        "winding_consistent": consistent,
        "manifold": watertight and bad_vertices == 0,
        "non_manifold_vertices": bad_vertices,
        "outward": volume is not None and volume > 0,
        "volume": volume,
        # Edge-connected pieces (single faces count): trimesh's split(only_watertight=False), without its scipy.
        "components": (int(len(np.unique(connected_labels(len(mesh.faces), *mesh.face_adjacency.T))))
                       if len(faces) < 2_000_000 else None),
    }
