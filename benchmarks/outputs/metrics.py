"""How close a mesh is to another, both ways, with caps over the input's holes reported apart.

Shapes: meshes are ``(vertices (V, 3) float64, faces (F, 3) int64)``; points (P, 3) float64.

* *input → output*: points sampled uniformly by area on the input, their
  distance to the output mesh (libigl AABB, exact point-triangle distance);
* *output → input*: points sampled uniformly by area on the output (so a
  fraction of points is a fraction of area), their distance to the input;
* *caps*: an output point whose closest input point lies on the input's open
  boundary (a hole's rim, after merging coincident vertices so UV seams are not
  rims) is on a cap over a hole: the winding number closed the hole there and
  no input surface exists to be near. Such points are counted apart.
"""

from __future__ import annotations

import numpy as np


def sample_surface(vertices, faces, n: int, seed: int = 0) -> np.ndarray:
    """(n, 3) points uniformly distributed by area on the triangles."""
    rng = np.random.default_rng(seed)
    tri = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    pick = rng.choice(len(faces), size=n, p=area / area.sum())
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    a, b, c = tri[pick, 0], tri[pick, 1], tri[pick, 2]
    return (1 - s)[:, None] * a + (s * (1 - r2))[:, None] * b + (s * r2)[:, None] * c


def closest(points, vertices, faces):
    """``(distance (P,), closest point (P, 3))`` from points to the mesh (libigl AABB)."""
    import igl

    v = np.ascontiguousarray(vertices, np.float64)
    f = np.ascontiguousarray(faces, np.int64)
    tree = igl.AABB()
    tree.init(v, f)
    sq, _, c = tree.squared_distance(v, f, np.ascontiguousarray(points, np.float64))
    return np.sqrt(sq), c


def boundary_samples(vertices, faces, spacing: float) -> np.ndarray:
    """(B, 3) points every ``spacing`` along the open boundary (seams merged), or (0, 3)."""
    import trimesh

    mesh = trimesh.Trimesh(vertices, faces, process=False)
    mesh.merge_vertices(digits_vertex=9)
    edges = mesh.edges_sorted
    uniq, count = np.unique(edges, axis=0, return_counts=True)
    rim = uniq[count == 1]
    if len(rim) == 0:
        return np.zeros((0, 3))
    a, b = mesh.vertices[rim[:, 0]], mesh.vertices[rim[:, 1]]
    steps = np.maximum(1, np.ceil(np.linalg.norm(b - a, axis=1) / spacing).astype(int))
    t = np.concatenate([np.arange(k + 1) / k for k in steps])
    i = np.repeat(np.arange(len(rim)), steps + 1)
    return a[i] + t[:, None] * (b[i] - a[i])


def on_cap(closest_points, rim: np.ndarray, tolerance: float) -> np.ndarray:
    """(P,) bool: the closest input point is (within ``tolerance``) on the rim."""
    if len(rim) == 0:
        return np.zeros(len(closest_points), dtype=bool)
    from scipy.spatial import cKDTree

    d, _ = cKDTree(rim).query(closest_points)
    return d <= tolerance


def compare(input_mesh, output_mesh, cell: float, n: int = 200_000, seed: int = 0) -> dict:
    """Distances both ways in units of ``cell``; see the module docstring.

    Returns ``{"in_to_out": {...}, "out_to_in": {...}}``, each with ``within_1.5`` (fraction of
    points within 1.5 cells), ``within_1`` and ``p50/p99/max`` (cells); ``out_to_in`` away from
    caps, plus ``cap_fraction`` (of output area) and the caps' own ``cap_p50/cap_max``.
    """
    (vi, fi), (vo, fo) = input_mesh, output_mesh
    pin = sample_surface(vi, fi, n, seed)
    d_io, _ = closest(pin, vo, fo)
    pout = sample_surface(vo, fo, n, seed + 1)
    d_oi, c_oi = closest(pout, vi, fi)
    rim = boundary_samples(vi, fi, cell / 20)
    cap = on_cap(c_oi, rim, cell / 20)
    return {
        "in_to_out": _summary(d_io / cell),
        "out_to_in": dict(_summary(d_oi[~cap] / cell), cap_fraction=float(cap.mean()),
                          **({"cap_p50": float(np.median(d_oi[cap] / cell)), "cap_max": float(d_oi[cap].max() / cell)}
                             if cap.any() else {"cap_p50": None, "cap_max": None})),
    }


def shell_distance(input_mesh, shell_vertices, cell: float, offset_cells: float) -> dict:
    """How far the vertices of an offset shell are from the input, against the wanted offset.

    Returns ``within_0.5`` (fraction of non-cap vertices with | |d| - |offset| | <= 0.5 cell), p50/p99/max of
    that deviation (cells), and ``cap_fraction``.
    """
    vi, fi = input_mesh
    d, c = closest(shell_vertices, vi, fi)
    cap = on_cap(c, boundary_samples(vi, fi, cell / 20), cell / 20)
    dev = np.abs(d[~cap] / cell - abs(offset_cells))
    return {
        "within_0.5": float(np.mean(dev <= 0.5)),
        "p50": float(np.median(dev)),
        "p99": float(np.quantile(dev, 0.99)),
        "max": float(dev.max()),
        "cap_fraction": float(cap.mean()),
    }


def vertices_within(input_mesh, points, cell: float, limit_cells: float = 1.0) -> dict:
    """Fraction of ``points`` (cap points excepted) within ``limit_cells`` of the input mesh."""
    vi, fi = input_mesh
    d, c = closest(points, vi, fi)
    cap = on_cap(c, boundary_samples(vi, fi, cell / 20), cell / 20)
    return {"within": float(np.mean(d[~cap] / cell <= limit_cells)), "max": float(d[~cap].max() / cell),
            "cap_fraction": float(cap.mean())}


def _summary(d: np.ndarray) -> dict:
    return {
        "within_1.5": float(np.mean(d <= 1.5)),
        "within_1": float(np.mean(d <= 1.0)),
        "p50": float(np.median(d)),
        "p99": float(np.quantile(d, 0.99)),
        "max": float(d.max()),
    }
