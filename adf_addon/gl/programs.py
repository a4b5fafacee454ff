"""Compile ``shaders/<name>.program.json`` into moderngl programs and feed them.

:class:`GLProgram` owns the slot assignment the interface prescribes (sampler
units, UBO bindings; GLSL 330 cannot write them in the source) and sets plain
uniforms by interface type, so renderers only pass name → value dicts.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ADFError
from ..shading import glsl_prelude
from ..shading.interface import ProgramInterface, load_program, with_defines
from ..shading.ubo import pack_block


class ShaderCompileError(ADFError):
    """GLSL did not compile or link; the message names the body file and line."""


class GLProgram:
    """A linked program plus its interface.

    Attributes:
        ctx: the moderngl context.
        iface: the :class:`ProgramInterface` it was built from.
        program: the ``moderngl.Program``.
    """

    def __init__(self, ctx, iface: ProgramInterface, version: int = 330):
        import moderngl

        self.ctx, self.iface = ctx, iface
        sources = {stage: glsl_prelude.stage_source(iface, stage, version) for stage in glsl_prelude.STAGES}
        try:
            self.program = ctx.program(
                vertex_shader=sources["vertex"].text,
                fragment_shader=sources["fragment"].text,
                fragment_outputs={a.name: a.location for a in iface.fragment_outputs},
            )
        except moderngl.Error as exc:
            log = str(exc)
            stage = "vertex" if "vertex_shader" in log else "fragment"
            log = glsl_prelude.explain_log(log, sources[stage])
            first = next((line for line in log.splitlines() if "error" in line.lower()), log.strip())
            raise ShaderCompileError(f"program {iface.name}: {first.strip()}") from None
        for s in iface.samplers:
            if s.name in self.program:
                self.program[s.name].value = s.slot
        for b in iface.blocks:
            name = glsl_prelude.block_name(b.name)
            if name in self.program:
                self.program[name].binding = b.slot
        self._buffers = {}

    def set_uniforms(self, values: dict) -> None:
        """Set plain uniforms (push constants); names the linker optimised away are skipped.

        Matrices are (4, 4) row-major arrays acting on column vectors.
        """
        for name, value in values.items():
            u = self.iface.uniform(name)  # KeyError: a name the interface does not declare
            if name not in self.program:
                continue
            if u.type.glsl.startswith("mat"):
                value = tuple(np.asarray(value, dtype=np.float64).T.reshape(-1))  # column-major
            elif u.type.components > 1:
                value = tuple(int(v) if u.type.is_integer else float(v) for v in np.asarray(value).reshape(-1))
            else:
                value = int(value) if u.type.is_integer else float(value)
            self.program[name].value = value

    def set_block(self, block_name: str, values: dict) -> None:
        """Pack ``values`` std140 into the block's buffer and bind it at the block's slot."""
        block = self.iface.block(block_name)
        data = pack_block(block, values)
        buf = self._buffers.get(block.name)
        if buf is None:
            buf = self._buffers[block.name] = self.ctx.buffer(reserve=block.size)
        buf.write(data)
        buf.bind_to_uniform_block(block.slot)

    def release(self) -> None:
        for buf in self._buffers.values():
            buf.release()
        self.program.release()


def build_program(ctx, name: str, search_path=None, version: int = 330, defines: dict | None = None) -> GLProgram:
    """Load, validate and compile program ``name`` (``defines``: a compile-time variant, e.g. ``sheets_variant``)."""
    return GLProgram(ctx, with_defines(load_program(name, search_path), defines), version)
