"""Cameras in float64 on the host; the GPU only ever sees ADF-local ``u`` space.

Conventions (OpenGL): ``view`` and ``projection`` are (4, 4) float64 arrays,
row-major as written, acting on column vectors: ``p_clip = projection @ view
@ p`` with ``p`` in mesh coordinates (homogeneous). NDC z in [-1, 1], camera
looking down -z of view space.

The ADF's ``u`` space maps its cube to [0, 1]^3: ``p = origin + size * u``.
:func:`u_to_clip` folds that into the matrix *in float64*, so large mesh
coordinates cancel before anything is rounded to float32 (a far-away ADF
keeps full precision on the GPU).

Named views follow Blender's viewport conventions in mesh coordinates (Z up):
front looks from -Y, back from +Y, right from +X, left from -X, top from +Z
(Y up on screen), iso from (+X, -Y, +Z).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass

import numpy as np

from ..core import camera_matrix
from .errors import CameraError

VIEWS = ("front", "back", "left", "right", "top", "iso")
#: view name → (direction from the target to the eye, up vector).
_VIEW_AXES = {
    "front": ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),
    "back": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "right": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "left": ((-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    "top": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "iso": ((1.0, -1.0, 1.0), (0.0, 0.0, 1.0)),
}
DEFAULT_FOV_DEG = 35.0


@dataclass(frozen=True)
class Camera(camera_matrix.ViewProjection):
    """A view and a projection matrix, (4, 4) float64 each, mesh coordinates."""

    view: np.ndarray
    projection: np.ndarray

    def __post_init__(self):
        for name in ("view", "projection"):
            m = np.asarray(getattr(self, name), dtype=np.float64)
            if m.shape != (4, 4) or not np.all(np.isfinite(m)):
                raise CameraError(f"camera {name} must be a finite 4x4 matrix, got shape {m.shape}")
            if abs(np.linalg.det(m)) < 1e-300 or not np.all(np.isfinite(np.linalg.inv(m))):
                raise CameraError(f"camera {name} matrix is singular")
            object.__setattr__(self, name, m)

    def to_dict(self) -> dict:
        return {"view": self.view.tolist(), "projection": self.projection.tolist()}

    @classmethod
    def from_dict(cls, doc) -> Camera:
        if not isinstance(doc, dict) or not {"view", "projection"} <= set(doc):
            raise CameraError("camera JSON must be an object with 'view' and 'projection' 4x4 matrices")
        try:
            return cls(np.array(doc["view"], dtype=np.float64), np.array(doc["projection"], dtype=np.float64))
        except (TypeError, ValueError) as exc:
            raise CameraError(f"camera matrices must be nested lists of numbers: {exc}") from None

    @classmethod
    def from_json(cls, text_or_path: str) -> Camera:
        """Parse a camera from a JSON file path or a JSON string."""
        text = text_or_path
        if not text_or_path.lstrip().startswith("{"):
            if not os.path.isfile(text_or_path):
                raise CameraError(f"camera file not found: {text_or_path}")
            with open(text_or_path, encoding="utf-8") as fh:
                text = fh.read()
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as exc:
            raise CameraError(f"camera is not valid JSON: {exc}") from None
        return cls.from_dict(doc)


# ------------------------------------------------------------------ matrices
def look_at(eye, target, up) -> np.ndarray:
    """(4, 4) float64 view matrix of an eye at ``eye`` looking at ``target`` (:class:`CameraError` when degenerate)."""
    return camera_matrix.look_at(eye, target, up, error=CameraError)


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) float64 OpenGL perspective projection (vertical field of view in degrees)."""
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    return camera_matrix.perspective_matrix(f / aspect, f, near, far)


def orthographic(half_height: float, aspect: float, near: float, far: float) -> np.ndarray:
    """(4, 4) float64 OpenGL orthographic projection of a view volume ``2*half_height`` tall."""
    return camera_matrix.orthographic_matrix(1.0 / (half_height * aspect), 1.0 / half_height, near, far)


def frame_box(origin, size: float, view: str = "iso", aspect: float = 1.0, ortho: bool = False,
              fov_y_deg: float = DEFAULT_FOV_DEG) -> Camera:
    """A camera that frames the cube ``[origin, origin + size]`` from a named ``view``."""
    origin = np.asarray(origin, dtype=np.float64)
    return frame_bounds(origin, origin + float(size), view, aspect, ortho, fov_y_deg)


def frame_bounds(lo, hi, view: str = "iso", aspect: float = 1.0, ortho: bool = False,
                 fov_y_deg: float = DEFAULT_FOV_DEG) -> Camera:
    """A camera that frames the box ``[lo, hi]`` (mesh coordinates) from a named ``view``.

    The box's bounding sphere fits the narrower field of view, so every view
    shows the whole box; near/far hug the sphere for depth precision.
    """
    if view not in _VIEW_AXES:
        raise CameraError(f"view must be one of {', '.join(VIEWS)}, got {view!r}")
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    centre = 0.5 * (lo + hi)
    radius = 0.5 * float(np.linalg.norm(hi - lo))
    if not (np.isfinite(radius) and radius > 0) or not (math.isfinite(aspect) and aspect > 0):
        raise CameraError("cannot frame an empty or non-finite box / aspect")
    direction, up = (np.asarray(v, dtype=np.float64) for v in _VIEW_AXES[view])
    direction /= np.linalg.norm(direction)
    half_fov = math.radians(fov_y_deg) / 2.0
    half_fov = min(half_fov, math.atan(math.tan(half_fov) * aspect))  # narrower of the two axes
    distance = radius / math.sin(half_fov)
    near, far = max(distance - 1.05 * radius, 1e-3 * radius), distance + 1.05 * radius
    view_m = look_at(centre + distance * direction, centre, up)
    if ortho:
        half_h = 1.02 * radius / min(1.0, aspect)
        return Camera(view_m, orthographic(half_h, aspect, near, far))
    return Camera(view_m, perspective(fov_y_deg, aspect, near, far))


def u_to_mesh(origin, size: float) -> np.ndarray:
    """(4, 4) float64 affine map from ADF ``u`` space to mesh coordinates."""
    m = np.eye(4) * float(size)
    m[3, 3] = 1.0
    m[:3, 3] = np.asarray(origin, dtype=np.float64)
    return m


def u_to_clip(camera: Camera, origin, size: float) -> np.ndarray:
    """(4, 4) float64 ``projection @ view @ u_to_mesh``: clip coordinates of ``u`` points."""
    # view @ T(origin) is formed first so the (possibly huge) translations cancel in float64.
    return camera.projection @ (camera.view @ u_to_mesh(origin, size))


def clip_to_u(camera: Camera, origin, size: float) -> np.ndarray:
    """(4, 4) float64 inverse of :func:`u_to_clip` (unprojects NDC points into ``u`` space)."""
    return np.linalg.inv(u_to_clip(camera, origin, size))


def _clip_corners(camera: Camera, origin, size: float) -> np.ndarray:
    """(8, 4) float64 clip coordinates of the cube's corners."""
    corners = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1, 1] for i in range(8)], dtype=np.float64)
    return corners @ u_to_clip(camera, origin, size).T


def camera_in_box(camera: Camera, origin, size: float) -> bool:
    """Does the near plane reach into the ADF cube (so its front faces may be clipped away)?

    True when any cube corner lies on the eye's side of the near plane (or behind the eye).
    """
    clip = _clip_corners(camera, origin, size)
    return bool(np.any(clip[:, 2] < -clip[:, 3]) or np.any(clip[:, 3] <= 0.0))


PROXIES = ("front", "back", "screen")


def proxy_mode(camera: Camera, origin, size: float) -> str:
    """Which geometry makes the tracer's fragments: one fragment per pixel the box covers.

    * ``front``: the cube's front faces (cull back faces) — whenever the near
      plane misses the cube. A far plane cutting the cube is harmless here:
      what lies beyond it is clipped for the tracer as for any geometry.
    * ``back``: the back faces (cull front faces) — the near plane cuts the
      cube (camera inside or close), but the far plane does not.
    * ``screen``: both planes cut the cube, so both face sets lose fragments:
      a full-screen quad (:func:`screen_quad_u`) instead; the tracer's own
      box test discards pixels off the cube.
    """
    if not camera_in_box(camera, origin, size):
        return "front"
    clip = _clip_corners(camera, origin, size)
    return "screen" if np.any(clip[:, 2] > clip[:, 3]) else "back"


def screen_quad_u(camera: Camera, origin, size: float) -> np.ndarray:
    """(4, 3) float32 u-space points that project to the NDC corners at z = 0 (a triangle strip).

    Drawn with the box proxy's vertex shader (``u_to_clip * pos``) they cover
    the whole viewport between the near and far planes.
    """
    ndc = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [-1, 1, 0, 1], [1, 1, 0, 1]], dtype=np.float64)
    h = ndc @ clip_to_u(camera, origin, size).T
    return (h[:, :3] / h[:, 3:4]).astype(np.float32)


def unproject(camera: Camera, ndc: np.ndarray) -> np.ndarray:
    """(N, 3) float64 mesh points of (N, 3) NDC points."""
    ndc = np.asarray(ndc, dtype=np.float64).reshape(-1, 3)
    h = np.concatenate([ndc, np.ones((len(ndc), 1))], axis=1) @ np.linalg.inv(camera.projection @ camera.view).T
    return h[:, :3] / h[:, 3:4]


def pixel_rays(camera: Camera, size) -> tuple[np.ndarray, np.ndarray]:
    """Rays through the pixel centres, as the tracer forms them, in mesh coordinates, float64.

    Args:
        size: (width, height) in pixels.

    Returns:
        ``(origins, directions)``, each (H, W, 3) float64, row 0 = top of the
        image; origins on the near plane, unit directions.
    """
    w, h = (int(v) for v in size)
    x = (np.arange(w) + 0.5) / w * 2.0 - 1.0
    y = 1.0 - (np.arange(h) + 0.5) / h * 2.0  # top row first
    gx, gy = np.meshgrid(x, y)
    near = unproject(camera, np.stack([gx, gy, -np.ones_like(gx)], -1).reshape(-1, 3))
    far = unproject(camera, np.stack([gx, gy, np.ones_like(gx)], -1).reshape(-1, 3))
    d = far - near
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return near.reshape(h, w, 3), d.reshape(h, w, 3)


def sphere_mask(camera: Camera, size, centre, radius: float) -> np.ndarray:
    """(H, W) bool: pixels whose centre ray meets the sphere (analytic silhouette reference)."""
    o, d = pixel_rays(camera, size)
    oc = o - np.asarray(centre, dtype=np.float64)
    b = np.einsum("hwc,hwc->hw", oc, d)
    c = np.einsum("hwc,hwc->hw", oc, oc) - radius * radius
    disc = b * b - c
    # A hit needs a real root in front of the near plane (t >= 0); inside the sphere counts too.
    return (disc >= 0) & ((-b + np.sqrt(np.maximum(disc, 0))) >= 0)
