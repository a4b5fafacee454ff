"""Errors of the shading layer (shader interfaces, settings, cameras).

All derive from :class:`adf_addon.core.errors.ADFError`, so the CLI and the
Blender operators print their one-line message instead of a traceback.
"""

from ..core.errors import ADFError, ParameterError


class ShaderInterfaceError(ADFError):
    """A ``*.program.json`` / ``*.interface.json`` file or a GLSL body is invalid."""


class CameraError(ParameterError):
    """A camera description (JSON or framing request) is unusable."""


__all__ = ["ADFError", "ParameterError", "ShaderInterfaceError", "CameraError"]
