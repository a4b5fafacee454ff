"""Where an object's ADF is drawn: object-space cameras, the Beside offset, the Over depth bias. No bpy.

Why non-uniform and negative scales need no step correction
------------------------------------------------------------
The tracer never marches in world space. Its camera is
``Camera(view @ world, projection)``: the object's world matrix is folded into
the view, so :func:`adf_addon.shading.camera.u_to_clip` maps the ADF's ``u``
space (its cube, a uniform scaling of the object's local space) straight to
clip space, and the shader unprojects every pixel's ray back into ``u``
space. That ray is the world ray transformed by the inverse world matrix — an
affine map, so still a straight line — and the shader normalises its
direction there. The field it samples is the object-space distance, which is
an exact (1-Lipschitz) bound on the object-space distance to the surface. So
every step is as conservative as for an unscaled object, whatever the scale,
shear or mirroring; the hit point, mapped back by the same matrix, is the
world-space intersection, and its depth comes from ``u_to_clip`` itself.
Marching in world space with object distances would instead have to shrink
each step by the smallest singular value of the world matrix's linear part.

Two consequences: ε, the iso-value and the safety factor act in the object's
local units (like the build's error and the modifiers' distances); and a
mirroring matrix (negative determinant) flips the proxy cube's winding, which
the draw handles by testing ``det(u_to_clip)`` like a mirroring camera.
"""

from __future__ import annotations

import numpy as np

from ...shading import camera as cam

#: Beside mode: the copy's shift along world +X, in widths of the object's world bounding box.
BESIDE_SHIFT = 1.2
#: Over mode: the ADF is pulled this many finest cells (in world units) towards the camera in
#: depth only, so it wins against its own mesh — the two surfaces differ by the reconstruction
#: error, and without a bias they would z-fight — while anything farther in front still hides it.
OVER_BIAS_CELLS = 2.0


def as_matrix(m) -> np.ndarray:
    """(4, 4) float64 array of a mathutils Matrix, nested rows or an array (rows as written)."""
    a = np.array([list(row) for row in m] if not isinstance(m, np.ndarray) else m, dtype=np.float64)
    if a.shape != (4, 4):
        raise ValueError(f"expected a 4x4 matrix, got shape {a.shape}")
    return a


def object_camera(view, projection, world) -> cam.Camera:
    """The camera whose "mesh coordinates" are the object's local space (see the module docstring).

    Raises:
        CameraError: the world matrix is singular (a zero scale): nothing can be drawn.
    """
    return cam.Camera(as_matrix(view) @ as_matrix(world), as_matrix(projection))


def max_scale(world) -> float:
    """Largest singular value of the world matrix's linear part: the longest a local unit gets."""
    return float(np.linalg.svd(as_matrix(world)[:3, :3], compute_uv=False)[0])


def world_bounds(world, local_corners) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` world-space axis-aligned bounds of local-space points (e.g. ``Object.bound_box``)."""
    p = np.asarray(local_corners, dtype=np.float64).reshape(-1, 3)
    w = as_matrix(world)
    q = p @ w[:3, :3].T + w[:3, 3]
    return q.min(axis=0), q.max(axis=0)


def beside_matrix(world, local_corners) -> np.ndarray:
    """The world matrix of the Beside copy: the object shifted by 1.2 world-bounds widths along +X."""
    lo, hi = world_bounds(world, local_corners)
    shift = np.eye(4)
    shift[0, 3] = BESIDE_SHIFT * float(hi[0] - lo[0])
    return shift @ as_matrix(world)


def _ndc_z_slope(projection: np.ndarray, depth: float) -> float:
    """d(NDC z)/d(view depth) of ``projection`` at view-space depth ``depth`` (a point at z = -depth)."""
    z = -projection[2, 2] * depth + projection[2, 3]
    w = -projection[3, 2] * depth + projection[3, 3]
    return (-projection[2, 2] * w + projection[3, 2] * z) / (w * w)


def near_distance(projection) -> float:
    """View depth of the near plane (NDC z = -1) of a perspective or orthographic projection."""
    p = as_matrix(projection)
    # Solve clip z = -clip w, i.e. (-p22 d + p23) = -(-p32 d + p33), for d.
    denom = p[2, 2] + p[3, 2]
    return float((p[2, 3] + p[3, 3]) / denom) if abs(denom) > 1e-300 else 0.0


def depth_biased(projection, view, world, centre_local, bias_world: float) -> np.ndarray:
    """``projection`` with NDC depth pulled towards the camera by ``bias_world`` world units near the object.

    The bias is a constant NDC offset (clip z -= δ·w, what glPolygonOffset's
    units do) sized so that at the view depth of ``centre_local`` it equals
    ``bias_world``: x and y are untouched, so the image does not move. Use it
    for depth only: the tracer's rays must come from the unbiased matrix
    (with a distant far plane, NDC z = 1 + δ lies beyond infinity).
    """
    p = as_matrix(projection)
    c = as_matrix(view) @ as_matrix(world) @ np.append(np.asarray(centre_local, dtype=np.float64), 1.0)
    depth = max(-float(c[2]), near_distance(p), 1e-9)
    delta = abs(_ndc_z_slope(p, depth)) * float(bias_world)
    bias = np.eye(4)
    bias[2, 3] = -delta  # row 2 of bias @ p is p[2] - delta * p[3]: clip z - delta * clip w
    return bias @ p
