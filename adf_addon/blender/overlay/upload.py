"""numpy arrays to ``gpu.types.GPUTexture`` — the stored pack's arrays as they are, no repacking.

``gpu.types.Buffer`` takes a numpy array through the buffer protocol, so a
texture of the zero-copy views :func:`..store.load_pack` returns costs one
memcpy into the buffer and the upload itself (a 9 MiB hash texture: about
10 ms on llvmpipe), where ``tolist()`` would spend seconds on a level-8 pack.
"""

from __future__ import annotations

import numpy as np

# uint16 arrays (the brick layout's quantised samples) become unsigned-normalised 16-bit textures.
from ...gpu.texture_layout import UNORM16_FORMATS, unorm16_upload_values

#: Texture formats by channel count (the pack only uses 1, 2 and 4 channels;
#: Blender has no RGB32F and uploads FLOAT buffers only).
FORMATS = {1: "R32F", 2: "RG32F", 4: "RGBA32F"}


def texture_size(array: np.ndarray) -> tuple[int, ...]:
    """GPUTexture size of an (H, W, C) or (D, H, W, C) array: (W, H) or (W, H, D)."""
    if array.ndim == 3:
        return (array.shape[1], array.shape[0])
    if array.ndim == 4:
        return (array.shape[2], array.shape[1], array.shape[0])
    raise ValueError(f"texture arrays are (H, W, C) or (D, H, W, C), got shape {array.shape}")


def gpu_texture(array: np.ndarray):
    """A float32 GPUTexture holding ``array`` (texel (x, y[, z]) = ``array[[z,] y, x]``)."""
    import gpu  # lazy: only while drawing, with a GPU context

    array = np.asarray(array)
    if array.shape[-1] not in FORMATS:
        raise ValueError(f"textures have 1, 2 or 4 channels, got shape {array.shape}")
    if array.dtype == np.uint16:
        a, fmt = np.ascontiguousarray(unorm16_upload_values(array)), UNORM16_FORMATS[array.shape[-1]]
    else:
        a, fmt = np.ascontiguousarray(array, dtype=np.float32), FORMATS[array.shape[-1]]
    buf = gpu.types.Buffer("FLOAT", a.size, a.reshape(-1))
    return gpu.types.GPUTexture(texture_size(a), format=fmt, data=buf)
