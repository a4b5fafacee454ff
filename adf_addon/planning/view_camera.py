"""The camera of a view plan: view and projection matrices plus the image size, and what it projects where.

Pure numpy (no bpy, no GL): :mod:`.view` plans with it; the Blender operator
fills it from a camera object (``calc_matrix_camera``) or a 3D viewport, the
scene benchmark from :meth:`ViewCamera.perspective`. Conventions as OpenGL's
and Blender's: the camera looks down its -z axis, clip-space NDC in [-1, 1]^3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core import camera_matrix
from ..core.errors import ParameterError


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """(4, 4) float64 world -> camera matrix of an eye at ``eye`` looking at ``target`` (camera looks down -z)."""
    return camera_matrix.look_at(eye, target, up)


def _resolution(w, h) -> tuple[int, int]:
    if not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1 for v in (w, h)):
        raise ParameterError(f"camera resolution must be positive integers, got {w!r} x {h!r}")
    return int(w), int(h)


@dataclass(frozen=True)
class ViewCamera(camera_matrix.ViewProjection):
    """What the planner needs of a camera.

    Attributes:
        view: (4, 4) float64 world -> camera (rigid; the camera looks down its -z axis).
        projection: (4, 4) float64 OpenGL projection (clip space, NDC z in [-1, 1]);
            perspective or orthographic (last row (0, 0, 0, 1)).
        width, height: image size in pixels.
    """

    view: np.ndarray
    projection: np.ndarray
    width: int
    height: int

    def __post_init__(self):
        for name in ("view", "projection"):
            m = np.asarray(getattr(self, name), dtype=np.float64)
            if m.shape != (4, 4) or not np.all(np.isfinite(m)) or abs(np.linalg.det(m)) < 1e-300:
                raise ParameterError(f"camera {name} must be a finite, invertible 4x4 matrix")
            object.__setattr__(self, name, m)
        w, h = _resolution(self.width, self.height)
        object.__setattr__(self, "width", w)
        object.__setattr__(self, "height", h)

    @classmethod
    def perspective(cls, position, target, up=(0.0, 0.0, 1.0), fov_deg: float = 40.0, width: int = 960,
                    height: int = 540, near: float = 0.1, far: float = 1000.0) -> ViewCamera:
        """A perspective camera whose ``fov_deg`` spans the larger image side (Blender's sensor fit *Auto*)."""
        width, height = _resolution(width, height)
        if not (0.0 < fov_deg < 180.0):
            raise ParameterError(f"field of view must be in (0, 180) degrees, got {fov_deg!r}")
        if not (0.0 < near < far):
            raise ParameterError(f"clip range must satisfy 0 < near < far, got {near!r}, {far!r}")
        t = math.tan(math.radians(fov_deg) / 2.0)
        tx, ty = (t, t * height / width) if width >= height else (t * width / height, t)
        p = camera_matrix.perspective_matrix(1.0 / tx, 1.0 / ty, near, far)
        return cls(look_at(position, target, up), p, width, height)

    @classmethod
    def orthographic(cls, position, target, up=(0.0, 0.0, 1.0), scale: float = 10.0, width: int = 960,
                     height: int = 540, near: float = 0.1, far: float = 1000.0) -> ViewCamera:
        """An orthographic camera whose view is ``scale`` units across the larger image side (Blender's
        *Orthographic Scale*)."""
        width, height = _resolution(width, height)
        if not (scale > 0 and 0.0 < near < far):
            raise ParameterError("orthographic scale must be positive and the clip range 0 < near < far")
        hx, hy = (scale / 2, scale / 2 * height / width) if width >= height else (scale / 2 * width / height,
                                                                                  scale / 2)
        p = camera_matrix.orthographic_matrix(1.0 / hx, 1.0 / hy, near, far)
        return cls(look_at(position, target, up), p, width, height)

    @property
    def focal_px(self) -> float:
        """Pixels per unit of ``x / z`` (perspective) or per world unit (orthographic): the larger axis."""
        return max(abs(self.projection[0, 0]) * self.width, abs(self.projection[1, 1]) * self.height) / 2.0

    def eye_space(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) float64 camera-space coordinates of (N, 3) world points."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return p @ self.view[:3, :3].T + self.view[:3, 3]

    def clip(self, points: np.ndarray) -> np.ndarray:
        """(N, 4) float64 clip coordinates of (N, 3) world points."""
        q = self.eye_space(points)
        return np.hstack([q, np.ones((len(q), 1))]) @ self.projection.T

    def in_view(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: the world points lie inside the view frustum (clip range included)."""
        c = self.clip(points)
        w = c[:, 3]
        return (w > 0) & np.all(np.abs(c[:, :3]) <= w[:, None], axis=1)

    def pixels(self, points: np.ndarray) -> np.ndarray:
        """(N, 2) float64 pixel coordinates (x right, y down, origin at the top-left corner) of points in view."""
        c = self.clip(points)
        ndc = c[:, :2] / c[:, 3:4]
        return np.stack([(ndc[:, 0] + 1.0) * self.width / 2.0, (1.0 - ndc[:, 1]) * self.height / 2.0], axis=1)

    def pixels_per_unit(self, points: np.ndarray) -> np.ndarray:
        """(N,) float64: the most pixels a world length of 1 at each point can span on screen (see the module
        docstring); ``inf`` at or behind the eye plane of a perspective camera."""
        q = self.eye_space(points)
        if not self.is_perspective:
            return np.full(len(q), self.focal_px)
        z = -q[:, 2]
        r = np.linalg.norm(q, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = self.focal_px * r / (z * z)
        return np.where(z > 0, s, np.inf)
