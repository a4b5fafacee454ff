"""Headless octree wireframe (``shaders/octree_wire.program.json``), lines coloured by level."""

from __future__ import annotations

import numpy as np

from ..core.adf import ADF
from ..shading import camera as cam
from ..shading.wire_geometry import octree_edges
from .context import get_context
from .programs import build_program
from .renderer import check_size
from .targets import Targets


class WireRenderer:
    """Draws the leaf edges of ``adf`` (levels ``min_level``..``max_level``)."""

    def __init__(self, adf: ADF, min_level: int = 0, max_level: int | None = None, ctx=None, search_path=None):
        self.ctx = ctx or get_context()
        self.adf = adf
        self.prog = build_program(self.ctx, "octree_wire", search_path)
        positions, levels = octree_edges(adf, min_level, max_level)
        self.vertex_count = len(positions)
        self._vbo = self.ctx.buffer(np.hstack([positions, levels[:, None]]).astype(np.float32).tobytes())
        self.vao = self.ctx.vertex_array(self.prog.program, [(self._vbo, "3f 1f", "pos", "level")])

    def draw(self, camera: cam.Camera) -> None:
        self.prog.set_uniforms({"u_to_clip": cam.u_to_clip(camera, self.adf.origin, self.adf.size)})
        self.ctx.enable(self.ctx.DEPTH_TEST)
        self.ctx.depth_func = "<="
        self.vao.render(self.ctx.LINES)

    def render(self, camera: cam.Camera, size=(256, 256)) -> np.ndarray:
        """(H, W, 4) uint8 RGBA image of the wire, top row first, alpha 0 off the lines."""
        targets = Targets(self.ctx, check_size(size), float_attachments=0)
        try:
            targets.use_and_clear()
            self.draw(camera)
            return targets.read_color()
        finally:
            targets.release()

    def release(self) -> None:
        self.vao.release()
        self._vbo.release()
        self.prog.release()
