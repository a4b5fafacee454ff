"""Zoomed-in views where leaves of different levels meet, and the crack pixels in them (cracks study).

The seed (4.4.1) says C0 cracks are "visible under zoom": a close-up here
looks head-on at a point of the mesh surface near which the leaf level
changes and sees 1/8 of the ADF's cube across (32 level-8 cells: 16 pixels
per level-8 cell at 512²) from 1.25 times that distance; the zoom is the
same at every level, so cracks of different levels compare. Only *clean*
views are kept: those where the project's tracer hits every pixel (no
silhouette, no grazing ray, no scan hole in view) and no ray starts inside
the solid (an eye inside would see the cut, not the surface), so that any
pixel another tracer or another field leaves empty there is a crack and
nothing else.
"""

from __future__ import annotations

import numpy as np

#: Close-up geometry: the width seen at the target as a fraction of the ADF's cube, and the eye's
#: distance in those widths.
WIDTH_OF_CUBE = 1.0 / 8.0
DISTANCE_IN_WIDTHS = 1.25


def transition_points(adf, mesh, count: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``count`` points on the mesh (area-weighted, random) within 4 finest cells of a leaf-level change
    (the 6 points 4 cells away along the axes are in leaves of another level than the point's).

    Returns ``(points, normals)``: (K, 3) mesh points and their faces' unit normals.
    """
    from adf_addon.core.sampling import leaf_level_at

    rng = np.random.default_rng(seed)
    v, f = mesh.vertices, mesh.faces
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    area = np.linalg.norm(n, axis=1)
    tries = 50 * count
    tri = rng.choice(len(f), size=tries, p=area / area.sum())
    r1, r2 = rng.random(tries), rng.random(tries)
    s = np.sqrt(r1)
    p = (1 - s)[:, None] * a[tri] + (s * (1 - r2))[:, None] * b[tri] + (s * r2)[:, None] * c[tri]
    level = leaf_level_at(adf, p)
    change = np.zeros(tries, dtype=bool)
    for axis in range(3):
        for sign in (-1.0, 1.0):
            off = np.zeros(3)
            off[axis] = sign * 4 * adf.finest_cell
            change |= leaf_level_at(adf, p + off) != level
    keep = np.flatnonzero(change)[:count]
    return p[keep], n[tri[keep]] / area[tri[keep], None]


def closeup_camera(point, normal, cube_size: float):
    """A perspective camera on the normal's side of ``point`` looking straight at it."""
    from adf_addon.shading import camera as cam

    normal = np.asarray(normal, dtype=np.float64)
    width = WIDTH_OF_CUBE * cube_size
    distance = DISTANCE_IN_WIDTHS * width
    eye = np.asarray(point, dtype=np.float64) + distance * normal
    up = (0.0, 0.0, 1.0) if abs(normal[2]) < 0.9 else (0.0, 1.0, 0.0)
    fov = np.degrees(2.0 * np.arctan(0.5 / DISTANCE_IN_WIDTHS))
    return cam.Camera(cam.look_at(eye, point, up), cam.perspective(fov, 1.0, 0.1 * distance, 3.0 * distance))


def clean_views(renderer, adf, mesh, size, want: int, seed: int = 0) -> list:
    """Up to ``want`` clean close-up cameras at level transitions (see the module docstring)."""
    from adf_addon.shading.trace_settings import TraceSettings

    points, normals = transition_points(adf, mesh, 20 * want, seed)
    views = []
    for p, n in zip(points, normals, strict=True):
        camera = closeup_camera(p, n, adf.size)
        img = renderer.render(camera, size, TraceSettings())
        # A ray that starts inside the solid is a hit after 1 iteration, at the near plane.
        if img.hit_mask.all() and np.all(img.stats[..., 0] > 1):
            views.append(camera)
            if len(views) == want:
                break
    return views


def crack_pixels(img) -> dict:
    """Pixels a clean view leaves empty: all of them (``empty``) and the isolated ones (``pinholes``:
    an empty pixel whose 8 neighbours all hit, the thinnest cracks)."""
    empty = ~img.hit_mask
    pad = np.pad(empty, 1, constant_values=False)
    h, w = empty.shape
    neighbours = sum(pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w].astype(np.int32)
                     for dy in (-1, 0, 1) for dx in (-1, 0, 1) if (dy, dx) != (0, 0))
    return {"empty": int(empty.sum()), "pinholes": int((empty & (neighbours == 0)).sum()),
            "capped": int((img.status == 3).sum())}


def wall_mask(adf, img, eps: float) -> np.ndarray:
    """(H, W) bool: hits of the project's tracer where the field is more than eps from c + eps (|f - eps| > eps).

    The project's tracer stops where the field first reaches c + eps, so on a
    continuous field a hit has f = eps (up to float32 rounding). A hit whose
    field is more than eps away from that was drawn at a face where the field
    jumps by more than eps: the ray went through a crack (the leaf before the
    face clear, the one after it below c + eps at its entry) that a tracer
    testing |d - c| < eps at its samples would leave as a hole, and the
    project's tracer drew the crack's wall (the face between the two leaves).
    Smaller jumps are drawn the same way but not counted.
    """
    from adf_addon.core import sample

    # Rays that start inside are immediate hits at the near plane, far from the surface: not walls.
    hit = img.hit_mask & (img.stats[..., 0] > 1)
    mask = np.zeros_like(hit)
    if hit.any():
        points = adf.origin + adf.size * img.hit[hit][:, :3].astype(np.float64)
        mask[hit] = np.abs(sample(adf, points) - eps) > eps
    return mask


def depth_shift(img, ref, size: float) -> dict:
    """Distance (mesh units) between the hit points of two frames of the same camera where both hit."""
    both = img.hit_mask & ref.hit_mask
    if not both.any():
        return {"mean": None, "p99": None, "max": None}
    d = np.linalg.norm(img.hit[both][:, :3].astype(np.float64) - ref.hit[both][:, :3], axis=1) * size
    return {"mean": float(d.mean()), "p99": float(np.percentile(d, 99)), "max": float(d.max())}
