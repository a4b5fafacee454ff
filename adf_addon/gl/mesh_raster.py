"""Reference images: the source mesh rasterised with the tracer's camera (``shaders/mesh.program.json``).

Both images live in the same u space and use the same headlight Phong, so
silhouettes (alpha) and surface points (``hit``) compare pixel for pixel.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..shading import camera as cam
from .context import get_context
from .programs import build_program
from .renderer import check_size
from .targets import Targets


@dataclass
class MeshImage:
    """A rasterised frame.

    Attributes:
        color: (H, W, 4) uint8 RGBA, top row first, alpha 0 where no triangle covers the pixel centre.
        hit: (H, W, 4) float32: u-space surface point at the pixel centre, w = 1 where covered.
        seconds: finish()-bracketed draw time.
    """

    color: np.ndarray
    hit: np.ndarray
    seconds: float

    @property
    def mask(self) -> np.ndarray:
        """(H, W) bool coverage."""
        return self.hit[..., 3] > 0.5


def vertex_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(V, 3) float64 unit area-weighted vertex normals of (V, 3) ``vertices`` and (F, 3) ``faces``."""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    face_n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # length = 2 * area: the weight
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], face_n)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


class MeshRasterizer:
    """Rasterises one triangle mesh given in mesh coordinates, relative to an ADF's cube.

    Args:
        vertices: (V, 3) float mesh coordinates; faces: (F, 3) int.
        origin, size: the ADF cube the images are expressed in (u space).
    """

    def __init__(self, vertices, faces, origin, size: float, ctx=None, search_path=None):
        self.ctx = ctx or get_context()
        self.origin, self.size = np.asarray(origin, dtype=np.float64), float(size)
        self.prog = build_program(self.ctx, "mesh", search_path)
        u = ((np.asarray(vertices, dtype=np.float64) - self.origin) / self.size).astype(np.float32)
        normals = vertex_normals(vertices, faces).astype(np.float32)
        self._vbo = self.ctx.buffer(np.hstack([u, normals]).tobytes())
        self._ibo = self.ctx.buffer(np.asarray(faces, dtype=np.int32).tobytes())
        self.vao = self.ctx.vertex_array(
            self.prog.program, [(self._vbo, "3f 3f", "pos", "normal")], index_buffer=self._ibo, index_element_size=4
        )
        self._targets: Targets | None = None

    def eye_uniform(self, camera: cam.Camera) -> np.ndarray:
        """(4,) the ``eye`` uniform: u-space eye point (w=1) or direction to the eye (w=0, orthographic)."""
        if camera.is_perspective:
            return np.append((camera.position - self.origin) / self.size, 1.0)
        to_eye = np.linalg.inv(camera.view)[:3, 2]  # view-space +z in mesh coordinates
        return np.append(to_eye / np.linalg.norm(to_eye), 0.0)

    def draw(self, camera: cam.Camera) -> None:
        """Draw into the bound framebuffer (depth-tested, both faces: open meshes show their inside)."""
        self.prog.set_uniforms({"u_to_clip": cam.u_to_clip(camera, self.origin, self.size),
                                "eye": self.eye_uniform(camera)})
        ctx = self.ctx
        ctx.enable(ctx.DEPTH_TEST)
        ctx.depth_func = "<"
        ctx.disable(ctx.CULL_FACE | ctx.BLEND)
        self.vao.render()

    def render(self, camera: cam.Camera, size=(256, 256)) -> MeshImage:
        size = check_size(size)
        if self._targets is None or self._targets.size != size:
            if self._targets is not None:
                self._targets.release()
            self._targets = Targets(self.ctx, size, float_attachments=1)
        self._targets.use_and_clear()
        self.ctx.finish()
        start = time.perf_counter()
        self.draw(camera)
        self.ctx.finish()
        seconds = time.perf_counter() - start
        return MeshImage(self._targets.read_color(), self._targets.read_float(0), seconds)

    def release(self) -> None:
        if self._targets is not None:
            self._targets.release()
        for obj in (self.vao, self._vbo, self._ibo):
            obj.release()
        self.prog.release()
