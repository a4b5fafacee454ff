"""GPU representation of an ADF: float textures + uniforms for ``shaders/lib/adf_query.glsl``.

Pure numpy (no GL): :func:`pack` builds the textures, :mod:`.query_model`
emulates the shader's QUERY exactly and counts its probes, and
:func:`smooth_normal` is the reference of the shader's smooth normals.
"""

from .normals import smooth_normal
from .pack import LAYOUTS, TEXTURE_NAMES, UNIFORM_NAMES, GPUPack, pack
from .query_model import QueryResult, query
from .texture_layout import TextureLimitError

__all__ = [
    "LAYOUTS", "TEXTURE_NAMES", "UNIFORM_NAMES", "GPUPack", "pack", "smooth_normal", "QueryResult", "query",
    "TextureLimitError",
]
