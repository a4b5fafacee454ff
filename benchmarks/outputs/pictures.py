"""Shaded pictures of triangle meshes with matplotlib (orthographic, painter's algorithm, no GL).

Good enough to see what a remesh kept: flat-shaded triangles sorted back to front; an
optional per-face colour marks caps over holes.
"""

from __future__ import annotations

import numpy as np


def _view_matrix(azimuth: float, elevation: float) -> np.ndarray:
    a, e = np.radians(azimuth), np.radians(elevation)
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, np.cos(e), -np.sin(e)], [0, np.sin(e), np.cos(e)]])
    return rx @ rz


def draw(ax, vertices, faces, *, up: str = "y", azimuth=30.0, elevation=15.0, face_color=None, title=""):
    """Draw the mesh into a matplotlib axis; ``face_color`` (F, 3) RGB in [0, 1] or None (grey)."""
    from matplotlib.collections import PolyCollection

    ax.set_axis_off()
    ax.set_title(title, fontsize=9)
    if len(faces) == 0:
        ax.text(0.5, 0.5, "empty", ha="center", va="center", transform=ax.transAxes)
        return
    v = np.asarray(vertices, np.float64)
    if up == "y":
        v = v[:, [0, 2, 1]] * np.array([1, -1, 1])
    v = (v - v.mean(0)) @ _view_matrix(azimuth, elevation).T  # x right, y depth, z up
    tri = v[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-30)
    light = np.array([-0.4, -0.8, 0.45])
    light /= np.linalg.norm(light)
    shade = 0.25 + 0.75 * np.abs(n @ light)
    base = np.full((len(faces), 3), 0.78) if face_color is None else np.asarray(face_color, float)
    colors = np.clip(base * shade[:, None], 0, 1)
    order = np.argsort(-tri[:, :, 1].mean(1))  # far (large depth) first
    polys = tri[order][:, :, [0, 2]]
    ax.add_collection(PolyCollection(polys, facecolors=colors[order], edgecolors="none", antialiaseds=False))
    lo, hi = polys.reshape(-1, 2).min(0), polys.reshape(-1, 2).max(0)
    pad = 0.03 * (hi - lo).max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal")


def panel(path, meshes, *, up="y", azimuth=30.0, elevation=15.0, dpi=110):
    """A row of pictures: ``meshes`` is a list of ``(title, vertices, faces, face_color or None)``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(meshes), figsize=(3.2 * len(meshes), 3.4))
    for ax, (title, v, f, colour) in zip(np.atleast_1d(axes), meshes, strict=True):
        draw(ax, v, f, up=up, azimuth=azimuth, elevation=elevation, face_color=colour, title=title)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)


def sections(path, curves, *, axis: int = 2, at: float | None = None, dpi=110, title=""):
    """Cross-sections of meshes by the plane ``x[axis] = at`` (default: the first mesh's middle).

    ``curves`` is a list of ``(label, vertices, faces, colour)``; each mesh's section is drawn as
    line segments (trimesh's mesh-plane intersection), so nested offset shells show as nested curves.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from trimesh.intersections import mesh_plane

    normal = np.eye(3)[axis]
    if at is None:
        v0 = np.asarray(curves[0][1])
        at = float((v0[:, axis].min() + v0[:, axis].max()) / 2)
    keep = [a for a in range(3) if a != axis]
    fig, ax = plt.subplots(figsize=(6.2, 5.0))
    for label, v, f, colour in curves:
        import trimesh

        seg = mesh_plane(trimesh.Trimesh(v, f, process=False), normal, normal * at)
        ax.add_collection(LineCollection(seg[:, :, keep], colors=colour, linewidths=0.8, label=label))
    ax.autoscale()
    ax.set_aspect("equal")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    ax.set_title(title, fontsize=9)
    ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
