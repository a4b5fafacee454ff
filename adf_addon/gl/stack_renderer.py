"""Headless frames of an operation stack's combined field (``shaders/stack_trace.program.json``).

The operands' packs go into one set of shared textures once (:mod:`adf_addon.gpu.stack_pack`); the program is
compiled for the stack's shape (:mod:`adf_addon.shading.stack_program`). :meth:`StackRenderer.set_stack` takes
new numbers — moved operands, another blend radius or t — for the next frame without compiling or uploading
anything; a stack of another shape needs a renderer of its own.
"""

from __future__ import annotations

from ..core.errors import ParameterError
from ..fields.stack import Stack
from ..gpu.stack_pack import stack_pack
from ..shading import camera as cam
from ..shading.interface import load_program
from ..shading.stack_params import stack_frame
from ..shading.stack_program import stack_interface, stack_shape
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
    """

    def __init__(self, stack: Stack, packs=None, ctx=None, search_path=None):
        self.ctx = ctx or get_context()
        self.packs = list(packs) if packs is not None else [make_pack(o.adf, layout="auto") for o in stack.operands]
        limits = {"2d": self.ctx.info["GL_MAX_TEXTURE_SIZE"], "3d": self.ctx.info["GL_MAX_3D_TEXTURE_SIZE"]}
        self.shared = stack_pack(self.packs, limits)
        self.shape = stack_shape(stack, [p.uniforms for p in self.packs])
        iface = load_program("stack_trace", search_path)
        self.prog = GLProgram(self.ctx, stack_interface(iface, self.shape, search_path))
        self.textures = upload_textures(self.ctx, self.shared.textures, self.prog.iface)
        self._init_proxy()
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
        self.prog.set_block("params", frame.trace_block(settings, camera, viewport or (0, 0, w, h)))
        self.prog.set_block("stack", frame.stack_block)
        bind_textures(self.textures, self.prog.iface)
        self._draw_proxy(camera, frame.origin, frame.size)

    def release(self) -> None:
        self._release_frames()
        for tex in self.textures.values():
            tex.release()
        self.prog.release()
