"""A dependency-free PNG writer for RGBA8 images (the CLI must not need Pillow)."""

from __future__ import annotations

import struct
import zlib

import numpy as np

from .errors import ParameterError


def write_png(path: str, rgba: np.ndarray) -> None:
    """Write (H, W, 4) uint8 ``rgba`` (top row first) to ``path``.

    Raises:
        ParameterError: the file cannot be written.
    """
    a = np.ascontiguousarray(rgba, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] != 4:
        raise ValueError(f"expected (H, W, 4) uint8, got {a.shape}")
    h, w = a.shape[:2]
    raw = np.concatenate([np.zeros((h, 1), np.uint8), a.reshape(h, w * 4)], axis=1).tobytes()  # filter 0 rows

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b"")
    try:
        with open(path, "wb") as fh:
            fh.write(png)
    except OSError as exc:
        raise ParameterError(f"cannot write {path}: {exc.strerror or exc}") from None
