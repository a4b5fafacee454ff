"""The GLSL reconstruction at arbitrary points: ``gpu_sample(adf, points)``.

Points go into an RGBA32F texture (u space, one point per texel, rows of
``width``); one full-target draw runs ``adf_distance``/``adf_gradient`` per
texel into two RGBA32F targets. Large inputs are processed in chunks.
"""

from __future__ import annotations

import numpy as np

from ..core.adf import ADF
from ..core.errors import ParameterError
from ..shading.interface import sheets_variant
from .adf_textures import ADFTextures, make_pack
from .context import get_context
from .geometry import quad_vao
from .programs import build_program
from .targets import Targets

DEFAULT_WIDTH = 1024
#: Points per draw: 1024 x 1024 texels keeps each target at 16 MiB.
CHUNK = DEFAULT_WIDTH * 1024


class GPUSampler:
    """Evaluates one packed ADF at point batches; reuse it for many calls."""

    def __init__(self, adf: ADF, pack=None, layout: str = "hash", ctx=None, search_path=None):
        self.ctx = ctx or get_context()
        self.adf = adf
        self.pack = pack if pack is not None else make_pack(adf, layout=layout)
        self.prog = build_program(self.ctx, "gpu_sample", search_path, defines=sheets_variant(self.pack.uniforms))
        self.adf_tex = ADFTextures(self.ctx, adf, self.pack, self.prog.iface, provided_elsewhere=("points",))
        self.vao = quad_vao(self.ctx, self.prog.program)
        self.last_probes: np.ndarray | None = None
        self.last_levels: np.ndarray | None = None

    def sample_u(self, u: np.ndarray):
        """Distances (N,) float64 (mesh units) and gradients (N, 3) float64 at (N, 3) u-space points.

        Also sets ``last_levels`` / ``last_probes`` (N,) int64: leaf level and hash/grid probes per point.
        """
        u = np.asarray(u, dtype=np.float32).reshape(-1, 3)
        dist, grad = np.empty(len(u)), np.empty((len(u), 3))
        levels, probes = np.empty(len(u), np.int64), np.empty(len(u), np.int64)
        for start in range(0, len(u), CHUNK):
            part = slice(start, min(start + CHUNK, len(u)))
            d4, g4 = self._draw(u[part])
            dist[part], grad[part] = d4[:, 0], g4[:, :3]
            levels[part], probes[part] = np.rint(d4[:, 1]), np.rint(d4[:, 2])
        self.last_levels, self.last_probes = levels, probes
        return dist, grad

    def sample(self, points: np.ndarray):
        """Distances (N,) and gradients (N, 3), float64, at (N, 3) mesh-space ``points``."""
        p = np.asarray(points, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
            raise ParameterError(f"points must be a finite (N, 3) array, got shape {p.shape}")
        # float64 subtraction first: only the small local offsets are rounded to float32.
        return self.sample_u((p - self.adf.origin) / self.adf.size)

    def _draw(self, u: np.ndarray):
        n = len(u)
        width = min(DEFAULT_WIDTH, max(n, 1))
        rows = -(-n // width)
        texels = np.zeros((rows * width, 4), dtype=np.float32)
        texels[:n, :3] = u
        points_tex = self.ctx.texture((width, rows), 4, texels.tobytes(), dtype="f4")
        points_tex.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
        targets = Targets(self.ctx, (width, rows), float_attachments=1, color_dtype="f4")
        try:
            self.prog.set_uniforms({**self.adf_tex.uniforms, "point_count": n, "points_width": width})
            self.adf_tex.bind(self.prog.iface)
            points_tex.use(location=self.prog.iface.sampler("points").slot)
            targets.use_and_clear()
            self.ctx.disable(self.ctx.DEPTH_TEST | self.ctx.BLEND | self.ctx.CULL_FACE)
            self.vao.render(self.ctx.TRIANGLE_STRIP)
            # Attachment 0 is float here too (color_dtype f4): read both un-flipped, row = point row.
            d = np.frombuffer(targets.fbo.read(components=4, attachment=0, dtype="f4"), np.float32)
            g = np.frombuffer(targets.fbo.read(components=4, attachment=1, dtype="f4"), np.float32)
        finally:
            targets.release()
            points_tex.release()
        return d.reshape(-1, 4)[:n].astype(np.float64), g.reshape(-1, 4)[:n].astype(np.float64)

    def release(self) -> None:
        self.vao.release()
        self.adf_tex.release()
        self.prog.release()


def gpu_sample(adf: ADF, points: np.ndarray, pack=None, layout: str = "hash"):
    """GLSL ``adf_distance`` and ``adf_gradient`` at (N, 3) mesh points.

    Returns:
        ``(distances, gradients)``: (N,) float64 mesh units and (N, 3) float64
        (mesh units per mesh unit, not normalised), as :func:`adf_addon.core.sample`
        and :func:`adf_addon.core.gradient` define them.
    """
    sampler = GPUSampler(adf, pack=pack, layout=layout)
    try:
        return sampler.sample(points)
    finally:
        sampler.release()
