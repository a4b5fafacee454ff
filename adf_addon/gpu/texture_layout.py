"""How 1-D arrays become float textures within the GPU's size limits.

Blender uploads only FLOAT buffers, so every texture here is float32 and every
integer is stored as an exact float (``|v| < 2^24``). 1-D data of ``n`` items
(``C`` channels each) is wrapped into rows of a fixed ``width``: item ``i``
lives at texel ``(x, y) = (i % width, i // width)``, i.e. ``tex[y, x]``.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import ADFError

#: Largest side of a 2D texture we rely on (GL_MAX_TEXTURE_SIZE of desktop GPUs).
MAX_2D_SIDE = 16384
#: Largest side of a 3D texture we rely on (GL_MAX_3D_TEXTURE_SIZE).
MAX_3D_SIDE = 2048
#: Default row width of wrapped 1-D data: a multiple of 8, so the 2 or 8
#: texels of one leaf never straddle two rows.
DEFAULT_WIDTH = 4096
#: Integers up to this bound (exclusive) are exact in float32.
MAX_EXACT_INT = 1 << 24


class TextureLimitError(ADFError):
    """The ADF does not fit the GPU texture limits."""


def check_exact(name: str, values: np.ndarray) -> None:
    """Raise unless integer ``values`` are all exactly representable in float32."""
    top = float(np.abs(values).max()) if values.size else 0.0
    if top >= MAX_EXACT_INT:
        raise TextureLimitError(
            f"{name}: value {top:.0f} is not exact in float32 (limit 2^24); "
            f"the ADF is too large for the float-texture layout"
        )


def wrap_rows(data: np.ndarray, width: int = DEFAULT_WIDTH, fill: float = 0.0,
              max_side: int = MAX_2D_SIDE, name: str = "texture") -> np.ndarray:
    """Wrap (n, C) items into a (H, W, C) float32 texture, row-major, padded with ``fill``.

    The width is ``min(width, n)`` rounded up to a multiple of 8 (a short array
    does not pay for a 4096-wide row). If ``H`` would exceed ``max_side`` the
    width grows up to ``max_side``; if even a ``max_side`` square cannot hold
    the data a :class:`TextureLimitError` is raised: data is never truncated.
    """
    data = np.asarray(data, dtype=np.float32)
    if data.ndim == 1:
        data = data[:, None]
    n, channels = data.shape
    if not 1 <= channels <= 4:
        raise ValueError(f"{name}: {channels} channels (1..4 allowed)")
    if width <= 0 or width % 8:
        raise ValueError(f"{name}: texture width must be a positive multiple of 8, got {width}")
    w = min(width, max(8, -(-n // 8) * 8), max_side)
    if -(-n // w) > max_side:
        w = max_side - max_side % 8
    h = max(1, -(-n // w))
    if h > max_side:
        raise TextureLimitError(
            f"{name}: {n} texels do not fit a {max_side} x {max_side} texture; "
            f"build the ADF with a lower max_level or a larger error"
        )
    out = np.full((h * w, channels), fill, dtype=np.float32)
    out[:n] = data
    return out.reshape(h, w, channels)


def texel_of(index: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) int64 texel of 1-D ``index`` (any shape) in rows of ``width``."""
    index = np.asarray(index, dtype=np.int64)
    return index % width, index // width


def fetch(texture: np.ndarray, index: np.ndarray) -> np.ndarray:
    """(..., C) float32 texels of 1-D ``index`` (...,) in a wrapped (H, W, C) texture (``texelFetch``)."""
    x, y = texel_of(index, texture.shape[1])
    return texture[y, x]


#: Blender texture formats of uint16 arrays (16-bit unorm) by channel count.
UNORM16_FORMATS = {1: "R16", 2: "RG16", 4: "RGBA16"}


def unorm16_upload_values(q: np.ndarray) -> np.ndarray:
    """float32 values whose float -> unorm16 conversion gives back the uint16 codes ``q`` exactly.

    Blender takes FLOAT buffers only, and the driver (or Blender's own
    conversion) turns each float f into ``round(f * 65535)`` — or, in some
    conversions, ``floor``. ``(q + 0.25) / 65535`` lands on ``q`` under both;
    the shader reads ``q / 65535`` back.
    """
    return ((np.asarray(q, dtype=np.float64) + 0.25) / 65535.0).astype(np.float32)
