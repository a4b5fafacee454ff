"""An ADF on the GPU: its pack's textures and uniforms, bound for one program interface.

The pack comes from :func:`adf_addon.gpu.pack` unless the caller supplies one
(tests pass stand-ins). ``adf_size`` is the one library uniform the host adds.
"""

from __future__ import annotations

from ..core.adf import ADF
from ..shading.interface import ProgramInterface
from .textures import TextureUploadError, bind_textures, missing_textures, upload_textures


def make_pack(adf: ADF, normals: bool = False, layout: str = "hash"):
    """``adf_addon.gpu.pack(adf, normals, layout)`` (imported lazily: it is a sibling package)."""
    from ..gpu import pack

    return pack(adf, normals=normals, layout=layout)


class ADFTextures:
    """Textures + library uniforms of one packed ADF, uploaded once and bound per draw.

    Attributes:
        pack: the GPUPack (``textures``: name → float32 array; ``uniforms``: name → number).
        uniforms: name → value of every library uniform the interface declares (incl. ``adf_size``).
    """

    def __init__(self, ctx, adf: ADF, pack, iface: ProgramInterface, provided_elsewhere=()):
        self.pack = pack
        missing = missing_textures(pack.textures, iface, provided_elsewhere)
        if missing:
            raise TextureUploadError(f"the GPU pack lacks textures {missing} that program {iface.name} samples")
        self.textures = upload_textures(ctx, pack.textures, iface)
        declared = {u.name for u in iface.uniforms}
        values = {**pack.uniforms, "adf_size": adf.size}
        self.uniforms = {k: v for k, v in values.items() if k in declared}

    def bind(self, iface: ProgramInterface) -> None:
        bind_textures(self.textures, iface)

    def release(self) -> None:
        for tex in self.textures.values():
            tex.release()
