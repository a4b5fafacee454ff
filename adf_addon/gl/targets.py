"""Offscreen render targets: one RGBA8 colour attachment, float attachments, a depth buffer."""

from __future__ import annotations

import numpy as np


class Targets:
    """A framebuffer of ``size`` = (width, height) pixels.

    Attachment 0 is RGBA8 (the image); attachments 1.. are RGBA32F (statistics,
    positions); depth is a float32 depth texture. Read-backs are flipped so row
    0 is the top of the image.
    """

    def __init__(self, ctx, size: tuple[int, int], float_attachments: int = 1, color_dtype: str = "f1"):
        self.ctx, self.size = ctx, (int(size[0]), int(size[1]))
        self.color = ctx.texture(self.size, 4, dtype=color_dtype)
        self.floats = [ctx.texture(self.size, 4, dtype="f4") for _ in range(float_attachments)]
        self.depth = ctx.depth_texture(self.size)
        self.fbo = ctx.framebuffer(color_attachments=[self.color, *self.floats], depth_attachment=self.depth)

    def use_and_clear(self) -> None:
        """Bind, set the viewport to the whole target and clear (colour 0, floats 0, depth 1)."""
        self.fbo.use()
        self.ctx.viewport = (0, 0, *self.size)
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)

    def read_color(self) -> np.ndarray:
        """(H, W, 4) uint8 RGBA, top row first."""
        w, h = self.size
        data = self.fbo.read(components=4, attachment=0, dtype="f1")
        return np.frombuffer(data, dtype=np.uint8).reshape(h, w, 4)[::-1].copy()

    def read_float(self, index: int) -> np.ndarray:
        """(H, W, 4) float32 of float attachment ``index`` (0-based among the floats), top row first."""
        w, h = self.size
        data = self.fbo.read(components=4, attachment=1 + index, dtype="f4")
        return np.frombuffer(data, dtype=np.float32).reshape(h, w, 4)[::-1].copy()

    def release(self) -> None:
        self.fbo.release()
        for tex in (self.color, *self.floats, self.depth):
            tex.release()
