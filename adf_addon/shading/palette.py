"""Host copy of the GLSL colour maps in ``shaders/lib/palette.glsl`` (legends, tests, Blender UI).

``tests/test_shaders.py`` parses the GLSL and checks these tables match it.
"""

from __future__ import annotations

import numpy as np

#: (13, 3) float32 RGB of octree levels 0..12 (deeper levels use the last colour).
LEVEL_COLORS = np.array(
    [
        (0.50, 0.50, 0.50), (0.45, 0.25, 0.65), (0.20, 0.35, 0.85), (0.15, 0.65, 0.95),
        (0.10, 0.70, 0.60), (0.30, 0.75, 0.25), (0.70, 0.85, 0.20), (0.98, 0.85, 0.20),
        (0.98, 0.55, 0.15), (0.90, 0.20, 0.15), (0.85, 0.20, 0.60), (0.98, 0.60, 0.80),
        (0.95, 0.95, 0.95),
    ],
    dtype=np.float32,
)
#: Colour of rays that hit the iteration cap in the iterations view.
CAPPED_COLOR = np.array((1.0, 0.0, 0.0), dtype=np.float32)
#: Iteration ramp end points: 1 iteration → ITER_FIRST, the cap → ITER_LAST (linear in between).
ITER_FIRST = np.array((0.80, 0.95, 0.60), dtype=np.float32)
ITER_LAST = np.array((0.03, 0.10, 0.40), dtype=np.float32)


def level_color(level) -> np.ndarray:
    """(..., 3) float32 colour of integer level(s)."""
    return LEVEL_COLORS[np.clip(np.asarray(level, dtype=np.int64), 0, len(LEVEL_COLORS) - 1)]


def iteration_color(iterations, cap: int) -> np.ndarray:
    """(..., 3) float32 ramp colour of iteration count(s) for a cap of ``cap``."""
    t = (np.asarray(iterations, dtype=np.float64) - 1.0) / max(cap - 1, 1) if cap > 1 else np.zeros_like(iterations)
    t = np.clip(t, 0.0, 1.0)[..., None]
    return ((1 - t) * ITER_FIRST + t * ITER_LAST).astype(np.float32)
