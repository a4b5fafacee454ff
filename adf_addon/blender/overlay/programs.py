"""The overlay's shaders, compiled once per session from the same ``shaders/`` files as every host.

Compiled on first use inside a draw (never at registration: the ``gpu``
module needs a GPU context) through :func:`adf_addon.shading.blender_info.create_shader`,
and dropped by :func:`clear` (unregister), so a re-enabled add-on recompiles
from its own files.

The search path is ``ADF_SHADER_PATH`` and then :func:`adf_addon.resources.shaders_dir`,
which finds ``shaders/`` both in a checkout and inside the installed
extension (where the package directory holds the staged copy).
"""

from __future__ import annotations

import os
from pathlib import Path

from ... import resources
from ...shading.blender_info import create_shader
from ...shading.interface import load_program

_COMPILED: dict = {}
#: Programs that failed to compile, with their error: re-raised, not recompiled on every redraw.
_FAILED: dict = {}


def search_path() -> list[Path]:
    extra = [Path(p) for p in os.environ.get("ADF_SHADER_PATH", "").split(os.pathsep) if p]
    return [*extra, resources.shaders_dir()]


def program(name: str):
    """``(interface, GPUShader)`` of program ``name`` (``trace`` or ``octree_wire``), compiled once."""
    compiled = _COMPILED.get(name)
    if compiled is None:
        if name in _FAILED:
            raise _FAILED[name]
        try:
            iface = load_program(name, search_path())
            compiled = _COMPILED[name] = (iface, create_shader(iface))
        except Exception as exc:
            _FAILED[name] = exc
            raise
    return compiled


def clear() -> None:
    _COMPILED.clear()
    _FAILED.clear()
