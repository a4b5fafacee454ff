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
from ...shading.interface import load_program, with_defines

_COMPILED: dict = {}
#: Programs that failed to compile, with their error: re-raised, not recompiled on every redraw.
_FAILED: dict = {}


def search_path() -> list[Path]:
    extra = [Path(p) for p in os.environ.get("ADF_SHADER_PATH", "").split(os.pathsep) if p]
    return [*extra, resources.shaders_dir()]


def program(name: str, defines: dict | None = None):
    """``(interface, GPUShader)`` of program ``name`` (``trace`` or ``octree_wire``), compiled once per
    variant (``defines``: e.g. ``shading.interface.sheets_variant`` of the ADF drawn)."""
    key = (name, tuple(sorted((defines or {}).items())))
    compiled = _COMPILED.get(key)
    if compiled is None:
        if key in _FAILED:
            raise _FAILED[key]
        try:
            iface = with_defines(load_program(name, search_path()), defines)
            compiled = _COMPILED[key] = (iface, create_shader(iface))
        except Exception as exc:
            _FAILED[key] = exc
            raise
    return compiled


def clear() -> None:
    _COMPILED.clear()
    _FAILED.clear()
