"""Upload a GPU pack's arrays as textures at the sampler units the interface assigns."""

from __future__ import annotations

import numpy as np

from ..core.errors import ADFError
from ..shading.interface import ProgramInterface


class TextureUploadError(ADFError):
    """A pack texture is missing, of the wrong rank, or beyond the context's limits."""


def upload_textures(ctx, textures: dict, iface: ProgramInterface) -> dict:
    """Create one nearest-filtered, edge-clamped texture per sampler of ``iface``.

    Args:
        textures: name → float32 (or int32) array, 2D as (H, W, C), 3D as (D, H, W, C), C in 1..4; a
            uint16 array becomes an R16 unorm texture (it reads as q / 65535 in the shader).
            Samplers of ``iface`` absent here are skipped (the caller binds them itself).

    Returns:
        sampler name → moderngl texture (already bound to its unit by :func:`bind_textures`).
    """
    out = {}
    for s in iface.samplers:
        if s.name not in textures:
            continue
        a = np.ascontiguousarray(textures[s.name])
        want_3d = s.type.endswith("_3D")
        if a.ndim != (4 if want_3d else 3) or not 1 <= a.shape[-1] <= 4:
            raise TextureUploadError(f"texture {s.name} has shape {a.shape}; sampler {s.type} needs "
                                     f"{'(D, H, W, C)' if want_3d else '(H, W, C)'} with C in 1..4")
        dtype = "i4" if s.type.startswith("INT") else "u4" if s.type.startswith("UINT") else "f4"
        if dtype == "f4" and a.dtype == np.uint16:
            dtype = "nu2"  # normalised 16-bit: the brick layout's quantised samples, 2 bytes per texel
        a = a.astype({"i4": np.int32, "u4": np.uint32, "f4": np.float32, "nu2": np.uint16}[dtype], copy=False)
        limit = ctx.info["GL_MAX_3D_TEXTURE_SIZE"] if want_3d else ctx.info["GL_MAX_TEXTURE_SIZE"]
        if max(a.shape[:-1]) > limit:
            raise TextureUploadError(f"texture {s.name} of shape {a.shape} exceeds this GPU's limit of {limit} texels")
        if want_3d:
            d, h, w, c = a.shape
            tex = ctx.texture3d((w, h, d), c, a.tobytes(), dtype=dtype, alignment=a.itemsize)
        else:
            h, w, c = a.shape
            tex = ctx.texture((w, h), c, a.tobytes(), dtype=dtype, alignment=a.itemsize)
        # texelFetch ignores filtering, but a sampler that uses texture() must not blend across cells.
        tex.filter = (ctx.NEAREST, ctx.NEAREST)
        tex.repeat_x = tex.repeat_y = False
        if want_3d:
            tex.repeat_z = False
        out[s.name] = tex
    return out


def bind_textures(textures: dict, iface: ProgramInterface) -> None:
    """Bind each texture to its sampler's unit."""
    for s in iface.samplers:
        if s.name in textures:
            textures[s.name].use(location=s.slot)


def missing_textures(textures: dict, iface: ProgramInterface, provided_elsewhere=()) -> list[str]:
    """Sampler names of ``iface`` that neither ``textures`` nor ``provided_elsewhere`` supply."""
    return [s.name for s in iface.samplers if s.name not in textures and s.name not in provided_elsewhere]
