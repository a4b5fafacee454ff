"""Camera matrices in float64, pure numpy: the one implementation both the planner and the renderers use.

Conventions (OpenGL, as Blender's): (4, 4) float64 arrays acting on column
vectors, ``p_clip = projection @ view @ p``; the camera looks down -z of view
space; NDC z in [-1, 1]. ``planning/view_camera.py`` (Build ADFs for View) and
``shading/camera.py`` (benchmarks, overlay, headless renders) build on these;
they live in the core because both layers may import it and neither may import
the other.
"""

from __future__ import annotations

import numpy as np

from .errors import ParameterError


def look_at(eye, target, up, error: type[ParameterError] = ParameterError) -> np.ndarray:
    """(4, 4) float64 world -> camera matrix of an eye at ``eye`` looking at ``target``.

    ``eye``, ``target``, ``up``: (3,) array-likes. Raises ``error`` (a
    :class:`ParameterError`, the caller's own subclass if it has one) when
    ``target`` equals ``eye`` or ``up`` is parallel to the view direction.
    """
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    f = target - eye
    if not np.linalg.norm(f) > 0:
        raise error("the camera's target must differ from its position")
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    if np.linalg.norm(s) < 1e-12:
        raise error("the camera's up vector is parallel to its view direction")
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective_matrix(sx: float, sy: float, near: float, far: float) -> np.ndarray:
    """(4, 4) float64 OpenGL perspective projection: ``sx``, ``sy`` are the x and y scales
    (1 / tan of the half field of view along each axis), ``0 < near < far`` the clip range."""
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = sx, sy
    m[2, 2], m[2, 3] = (far + near) / (near - far), 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def orthographic_matrix(sx: float, sy: float, near: float, far: float) -> np.ndarray:
    """(4, 4) float64 OpenGL orthographic projection: ``sx``, ``sy`` are the x and y scales
    (1 / half the view volume's width and height), ``near < far`` the clip range."""
    m = np.eye(4)
    m[0, 0], m[1, 1] = sx, sy
    m[2, 2], m[2, 3] = -2.0 / (far - near), -(far + near) / (far - near)
    return m



class ViewProjection:
    """What follows from a camera's (4, 4) float64 ``view`` and ``projection`` attributes alone; both
    camera classes (``planning.view_camera.ViewCamera``, ``shading.camera.Camera``) derive from it."""

    view: np.ndarray
    projection: np.ndarray

    @property
    def is_perspective(self) -> bool:
        """True unless the projection's last row is (0, 0, 0, 1) (orthographic)."""
        return not np.allclose(self.projection[3], (0.0, 0.0, 0.0, 1.0))

    @property
    def position(self) -> np.ndarray:
        """(3,) float64 eye position in the coordinates ``view`` maps from (its inverse's translation)."""
        return np.linalg.inv(self.view)[:3, 3]
