"""What the sphere tracer is asked to do, validated once, and its uniform values.

Shared by the headless renderer and the Blender viewport glue: both turn a
:class:`TraceSettings` plus a camera into the values of ``trace.program.json``
through :func:`trace_uniforms` / :func:`trace_block`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import camera as cam
from .errors import ParameterError

VIEW_MODES = {"shaded": 0, "iterations": 1, "levels": 2, "normals": 3}
NORMAL_MODES = {"gradient": 0, "smooth": 1}
#: Default hit tolerance in finest cells of the ADF: far below what its trilinear
#: reconstruction resolves, so it costs no accuracy, yet it ends grazing rays
#: sooner than a fixed fraction of the box would (and scales with the ADF).
DEFAULT_EPS_CELLS = 0.05
#: Floor of eps in u units (matches EPS_FLOOR_U in trace.frag.glsl): float32 cannot march finer.
EPS_FLOOR_U = 4.0e-7
DEFAULT_MAX_ITER = 64
MAX_ITER_LIMIT = 4096
#: Safety factor for surface ADFs: their error is up to 10% of |d| (seed section 4.3).
DEFAULT_SURFACE_SAFETY = 0.9
#: Over-relaxation (Keinert et al. 2014), on by default with a small factor: on the render benchmark's
#: level-8 surface ADFs (5 meshes, 3 views and the bunny's oblique one, llvmpipe, 512^2) omega 1.1 took
#: the fewest iterations in 12 of 16 views and within 0.09 of the fewest in the rest (2-7% fewer than
#: plain steps; 1.4-1.8 took more than plain), same hits (IoU 1, depth p99 0), about 3% faster frames.
#: See shaders/README.md.
DEFAULT_RELAX = True
DEFAULT_OMEGA = 1.1


@dataclass(frozen=True)
class TraceSettings:
    """Tracer settings.

    Attributes:
        mode: ``shaded`` | ``iterations`` | ``levels`` | ``normals``.
        normals: ``gradient`` (of the leaf's trilinear field) | ``smooth`` (normal texture, seed 4.4.2).
        iso: iso-value c in mesh units (0: the surface itself).
        eps: hit tolerance on |d - c| in mesh units; None: 0.05 of the ADF's finest cell.
        max_iter: iteration cap, 1..4096 (default 64, as in the seed's Fig. 4.3).
        safety: step scale; None: 0.9 for surface ADFs, 1.0 for global/boundary ones.
        relax: over-relaxed sphere tracing (Keinert et al. 2014) with factor ``omega``.
        omega: over-relaxation factor in [1, 2).
        keep_misses: write statistics (not colour) for rays that do not hit instead of discarding them.
    """

    mode: str = "shaded"
    normals: str = "gradient"
    iso: float = 0.0
    eps: float | None = None
    max_iter: int = DEFAULT_MAX_ITER
    safety: float | None = None
    relax: bool = DEFAULT_RELAX
    omega: float = DEFAULT_OMEGA
    keep_misses: bool = False

    def __post_init__(self):
        if self.mode not in VIEW_MODES:
            raise ParameterError(f"mode must be one of {', '.join(VIEW_MODES)}, got {self.mode!r}")
        if self.normals not in NORMAL_MODES:
            raise ParameterError(f"normals must be one of {', '.join(NORMAL_MODES)}, got {self.normals!r}")
        if not _finite(self.iso):
            raise ParameterError(f"iso must be a finite number, got {self.iso!r}")
        # eps = 0 is accepted and raised to the float32 floor by eps_mesh(), so no ray can stall.
        if self.eps is not None and not (_finite(self.eps) and self.eps >= 0):
            raise ParameterError(f"eps must be a finite number >= 0 (mesh units), got {self.eps!r}")
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, int) or not (
            1 <= self.max_iter <= MAX_ITER_LIMIT
        ):
            raise ParameterError(f"max_iter must be an integer in 1..{MAX_ITER_LIMIT}, got {self.max_iter!r}")
        if self.safety is not None and not (_finite(self.safety) and 0 < self.safety <= 1):
            raise ParameterError(f"safety must be in (0, 1], got {self.safety!r}")
        if not (_finite(self.omega) and 1 <= self.omega < 2):
            raise ParameterError(f"omega must be in [1, 2), got {self.omega!r}")

    def step_scale(self, kind: str) -> float:
        """The safety factor actually used for an ADF of ``kind``."""
        if self.safety is not None:
            return float(self.safety)
        return DEFAULT_SURFACE_SAFETY if kind == "surface" else 1.0

    def eps_mesh(self, adf) -> float:
        """The tolerance used for ``adf``, mesh units: the given or default eps, raised to the float32 floor."""
        eps = DEFAULT_EPS_CELLS * adf.finest_cell if self.eps is None else float(self.eps)
        return max(eps, EPS_FLOOR_U * adf.size)


def _finite(x) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x)


def trace_uniforms(camera: cam.Camera, origin, size: float) -> dict:
    """Plain uniforms of the trace program besides the library's: none (``u_to_clip`` is in the block, so the
    push constants stay within Blender's 128 bytes however the query library grows)."""
    return {}


def trace_block(settings: TraceSettings, camera: cam.Camera, adf, viewport, depth_camera=None,
                bounds=None) -> dict:
    """Members of the ``TraceParams`` block.

    Args:
        adf: the ADF (its origin, size and kind).
        viewport: (x, y, width, height) in pixels.
        depth_camera: the camera whose ``u_to_clip`` places the proxy and the depth (default ``camera``; the
            viewport overlay passes a depth-biased one, while the rays keep ``camera``'s exact inverse).
        bounds: the pack's ``trace_bounds`` rows (:mod:`adf_addon.gpu.trace_bounds`); rays start at the
            box of the row for ``iso + eps``. None (a pack stored before them, a peer): the unit cube.
    """
    from ..gpu.trace_bounds import box_for

    viewport = np.asarray(viewport, dtype=np.float64).reshape(4)
    box_lo, box_hi = box_for(bounds, float(settings.iso) + settings.eps_mesh(adf))
    return {
        "u_to_clip": cam.u_to_clip(depth_camera or camera, adf.origin, adf.size),
        "clip_to_u": cam.clip_to_u(camera, adf.origin, adf.size),
        "viewport": viewport,
        "iso": float(settings.iso),
        "eps": settings.eps_mesh(adf),
        "max_iter": int(settings.max_iter),
        "step_scale": settings.step_scale(adf.kind),
        "view_mode": VIEW_MODES[settings.mode],
        "normal_mode": NORMAL_MODES[settings.normals],
        "relax": int(bool(settings.relax)),
        "omega": float(settings.omega),
        "keep_misses": int(bool(settings.keep_misses)),
        "pad0": 0,
        "pad1": 0,
        "pad2": 0,
        "box_lo": np.append(box_lo, 0.0),
        "box_hi": np.append(box_hi, 0.0),
    }
