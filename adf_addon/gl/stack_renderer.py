"""Headless frames of an operation stack's combined field (``shaders/stack_trace.program.json``).

The operands' packs go into one set of shared textures once (:mod:`adf_addon.gpu.stack_pack`); the programs are
compiled for the stack's shape (:mod:`adf_addon.shading.stack_program`). :meth:`StackRenderer.set_stack` takes
new numbers — moved operands, another blend radius or t — for the next frame without compiling or uploading
anything; a stack of another shape needs a renderer of its own.

A frame is two draws: the cone pass (``shaders/stack_cone``) into a float target of one texel per block of
:data:`~adf_addon.shading.stack_program.CONE_BLOCK` pixels a side, then the tracer, whose rays start where
their block's cone found them clear of the surface.
"""

from __future__ import annotations

from ..core.errors import ParameterError
from ..fields.stack import Stack
from ..gpu.stack_pack import stack_pack
from ..shading import camera as cam
from ..shading.interface import load_program
from ..shading.stack_params import stack_frame
from ..shading.stack_program import CONE_PROGRAM, cone_target_size, stack_interface, stack_shape, uses_cone
from ..shading.trace_settings import TraceSettings
from .adf_textures import make_pack
from .context import get_context
from .programs import GLProgram
from .renderer import FrameRenderer
from .textures import bind_textures, upload_textures


class StackRenderer(FrameRenderer):
    """Renders a :class:`~adf_addon.fields.stack.Stack` with the stack tracer.

    Args:
        stack: the stack (its operands' ADFs and matrices, its steps).
        packs: the operands' GPU packs (default: ``adf_addon.gpu.pack`` of each, the stored layout).
        ctx: a moderngl context (default: the process-wide EGL one).
        search_path: shader search path.
        cone: run the cone pass where the shape allows it (:func:`~adf_addon.shading.stack_program.uses_cone`;
            False: every ray starts where it enters the boxes, for comparisons).
    """

    def __init__(self, stack: Stack, packs=None, ctx=None, search_path=None, cone: bool = True):
        self.ctx = ctx or get_context()
        self.packs = list(packs) if packs is not None else [make_pack(o.adf, layout="auto") for o in stack.operands]
        limits = {"2d": self.ctx.info["GL_MAX_TEXTURE_SIZE"], "3d": self.ctx.info["GL_MAX_3D_TEXTURE_SIZE"]}
        self.shared = stack_pack(self.packs, limits)
        self.shape = stack_shape(stack, [p.uniforms for p in self.packs])
        iface = load_program("stack_trace", search_path)
        self.prog = GLProgram(self.ctx, stack_interface(iface, self.shape, search_path))
        self.cone = GLProgram(self.ctx, stack_interface(load_program(CONE_PROGRAM, search_path), self.shape,
                                                        search_path)) if cone and uses_cone(self.shape) else None
        self.textures = upload_textures(self.ctx, self.shared.textures, self.prog.iface)
        self._init_proxy()
        if self.cone is not None:
            self._cone_vbo = self.ctx.buffer(reserve=4 * 3 * 4)
            self._cone_vao = self.ctx.vertex_array(self.cone.program, [(self._cone_vbo, "3f", "pos")])
        self._starts = None  # (size, texture, framebuffer) of the cone pass
        self._no_start = self.ctx.texture((1, 1), 4, bytes(16), dtype="f4")  # 0: every ray from its box entry
        self.set_stack(stack)

    def set_stack(self, stack: Stack) -> None:
        """Draw ``stack`` from now on: the same shape, other numbers (ParameterError for another shape, or for a
        step whose options do not fit)."""
        stack.validate()
        if stack_shape(stack, [p.uniforms for p in self.packs]).key != self.shape.key:
            raise ParameterError("this stack has another shape (operations, operands or layouts) than the "
                                 "renderer was compiled for: make a new renderer")
        self.stack = stack
        self.frame = stack_frame(stack, self.shared, [p.trace_bounds for p in self.packs])

    def draw(self, camera: cam.Camera, size, settings: TraceSettings, viewport=None) -> None:
        """Issue the stack's draw into the bound framebuffer (no clear, no read-back)."""
        w, h = size
        frame = self.frame
        viewport = viewport or (0, 0, w, h)
        block = frame.trace_block(settings, camera, viewport)
        start = self._cone_pass(camera, viewport, block) if self.cone is not None else self._no_start
        self.prog.set_block("params", block)
        self.prog.set_block("stack", frame.stack_block)
        bind_textures({**self.textures, "stack_start": start}, self.prog.iface)
        self._draw_proxy(camera, frame.origin, frame.size)

    def _cone_pass(self, camera: cam.Camera, viewport, block: dict):
        """Draw the cone pass for ``viewport`` into its target; returns the target's texture."""
        ctx, frame = self.ctx, self.frame
        size = cone_target_size(viewport)
        if self._starts is None or self._starts[0] != size:
            self._release_starts()
            texture = ctx.texture(size, 4, dtype="f4")
            texture.filter = (ctx.NEAREST, ctx.NEAREST)
            self._starts = (size, texture, ctx.framebuffer(color_attachments=[texture]))
        _, texture, target = self._starts
        drawing = ctx.fbo
        target.use()
        target.clear(0.0, 0.0, 0.0, 0.0)
        ctx.disable(ctx.DEPTH_TEST | ctx.CULL_FACE | ctx.BLEND)
        self.cone.set_block("params", block)
        self.cone.set_block("stack", frame.stack_block)
        bind_textures(self.textures, self.cone.iface)
        self._cone_vbo.write(cam.screen_quad_u(camera, frame.origin, frame.size).tobytes())
        self._cone_vao.render(ctx.TRIANGLE_STRIP)
        drawing.use()
        return texture

    def _release_starts(self) -> None:
        if self._starts is not None:
            self._starts[2].release()
            self._starts[1].release()
            self._starts = None

    def release(self) -> None:
        self._release_frames()
        self._release_starts()
        self._no_start.release()
        for tex in self.textures.values():
            tex.release()
        self.prog.release()
        if self.cone is not None:
            self._cone_vao.release()
            self._cone_vbo.release()
            self.cone.release()
