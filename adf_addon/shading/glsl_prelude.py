"""Full GLSL sources for moderngl: generated prelude + the program's bodies.

For each stage the prelude declares, from the :class:`ProgramInterface`:
``#version``, defines, UBO structs and blocks, plain uniforms, samplers, the
stage's inputs/outputs and varyings. Bodies follow, concatenated. The first
line of each body is recorded so :func:`explain_log` can turn a compiler's
global line numbers back into ``file:line`` (``#line`` cannot do it portably:
Mesa ignores its source-string number).

With GLSL 330 (the default, the most portable), block bindings and sampler
units cannot be written in ``layout(binding=)``: the host must assign them
from :attr:`Sampler.slot` / :attr:`UniformBlock.slot` after linking, which
:mod:`adf_addon.gl.programs` does. From 420 on they are written in the source.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from .interface import ProgramInterface

STAGES = ("vertex", "fragment")


@dataclass(frozen=True)
class StageSource:
    """The complete source of one stage.

    Attributes:
        stage: ``vertex`` | ``fragment``.
        text: prelude + bodies.
        bodies: the body files, in order.
        starts: 1-based line of ``text`` where each body begins.
    """

    stage: str
    text: str
    bodies: tuple[Path, ...]
    starts: tuple[int, ...] = ()

    def locate(self, line: int) -> str:
        """``file:line`` of global ``line`` (``<stage prelude>:line`` before the first body)."""
        for path, start in reversed(list(zip(self.bodies, self.starts, strict=True))):
            if line >= start:
                return f"{path.name}:{line - start + 1}"
        return f"<{self.stage} prelude>:{line}"


def block_name(block_instance: str) -> str:
    """GLSL name of the interface block that wraps UBO instance ``block_instance`` (host binds it by this name)."""
    return f"_{block_instance}_block"


def prelude(iface: ProgramInterface, stage: str, version: int = 330) -> str:
    """The declarations of ``stage`` (``vertex`` | ``fragment``) for GLSL ``version`` (330, 400-460)."""
    if stage not in STAGES:
        raise ValueError(f"stage must be one of {STAGES}")
    bindings = version >= 420
    lines = [f"#version {version} core", f"#define ADF_STAGE_{stage.upper()} 1", "#define ADF_HOST_MODERNGL 1"]
    lines += [f"#define {name} {value}" for name, value in iface.defines.items()]
    for block in iface.blocks:
        lines.append(block.typedef_source().rstrip())
        layout = f"std140, binding = {block.slot}" if bindings else "std140"
        lines.append(f"layout({layout}) uniform {block_name(block.name)} {{ {block.type_name} {block.name}; }};")
    lines += [f"uniform {u.type.glsl} {u.name};" for u in iface.uniforms]
    for s in iface.samplers:
        prefix = f"layout(binding = {s.slot}) " if bindings else ""
        lines.append(f"{prefix}uniform {s.glsl} {s.name};")
    if stage == "vertex":
        lines += [f"layout(location = {a.location}) in {a.type.glsl} {a.name};" for a in iface.vertex_inputs]
        lines += [f"{v.interpolation} out {v.type.glsl} {v.name};" for v in iface.varyings]
    else:
        lines += [f"{v.interpolation} in {v.type.glsl} {v.name};" for v in iface.varyings]
        lines += [f"layout(location = {a.location}) out {a.type.glsl} {a.name};" for a in iface.fragment_outputs]
    return "\n".join(lines) + "\n"


def stage_source(iface: ProgramInterface, stage: str, version: int = 330) -> StageSource:
    """Prelude + every body of ``stage``, with the line each body starts on."""
    parts = [prelude(iface, stage, version)]
    line = parts[0].count("\n") + 1
    bodies, starts = [], []
    for path, text in iface.sources(stage):
        body = text if text.endswith("\n") else text + "\n"
        parts.append(body)
        bodies.append(path)
        starts.append(line)
        line += body.count("\n")
    return StageSource(stage, "".join(parts), tuple(bodies), tuple(starts))


#: ``0:LINE(COL)`` (Mesa) and ``0(LINE)`` (NVIDIA) references to the single source string.
_LOG_REF = re.compile(r"\b0:(\d+)(\(\d+\))|\b0\((\d+)\)")


def explain_log(log: str, source: StageSource) -> str:
    """Rewrite a GLSL compiler log's line references to ``file:line``."""
    return _LOG_REF.sub(lambda m: source.locate(int(m.group(1) or m.group(3))) + (m.group(2) or ""), log)
