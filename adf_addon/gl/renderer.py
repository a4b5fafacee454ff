"""Headless sphere-traced images of an ADF (``shaders/trace.program.json``).

One draw of the unit-cube box proxy runs the tracer once per covered pixel
and writes three targets: the RGBA8 image (alpha 0 where nothing was hit),
``stats`` (iterations, probes, window depth, status) and ``hit`` (u-space
stop point, leaf level). The host keeps misses (``keep_misses``) so the
statistics cover every ray that entered the box.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import numpy as np

from ..core.adf import ADF
from ..core.errors import ParameterError
from ..shading import camera as cam
from ..shading.interface import sheets_variant
from ..shading.query_paths import query_defines
from ..shading.trace_settings import TraceSettings, trace_block, trace_uniforms
from .adf_textures import ADFTextures, make_pack
from .context import get_context
from .geometry import cube_vao
from .programs import build_program
from .targets import Targets

#: Status codes in ``stats[..., 3]`` (0: no ray, the pixel is outside the box proxy).
STATUS_NONE, STATUS_HIT, STATUS_MISS, STATUS_CAPPED = 0, 1, 2, 3
MAX_SIDE = 8192


@dataclass
class TraceImage:
    """One traced frame.

    Attributes:
        color: (H, W, 4) uint8 RGBA, top row first; alpha 0 where no ray was drawn.
        stats: (H, W, 4) float32: iterations, probes, window depth in [0, 1], status (STATUS_*).
        hit: (H, W, 4) float32: u-space point where the ray stopped, leaf level (-1: not drawn).
        gpu_seconds: seconds of the trace draw, finish()-bracketed (median over repeats).
    """

    color: np.ndarray
    stats: np.ndarray
    hit: np.ndarray
    gpu_seconds: float | None = None

    @property
    def status(self) -> np.ndarray:
        """(H, W) int32 status of every pixel."""
        return np.rint(self.stats[..., 3]).astype(np.int32)

    @property
    def hit_mask(self) -> np.ndarray:
        """(H, W) bool: pixels whose ray hit the iso-surface."""
        return self.status == STATUS_HIT


def check_size(size) -> tuple[int, int]:
    """Validate an image size (width, height) in pixels."""
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ParameterError(f"size must be two integers WIDTH HEIGHT, got {size!r}") from None
    if not (1 <= w <= MAX_SIDE and 1 <= h <= MAX_SIDE):
        raise ParameterError(f"image size must be within 1..{MAX_SIDE} pixels per side, got {w}x{h}")
    return w, h


class FrameRenderer:
    """What every traced frame shares: the box proxy's geometry, the targets, the timed draws and the read-back.

    A subclass sets ``ctx`` and ``prog`` and calls :meth:`_init_proxy`, and implements :meth:`draw`, which sets
    its program's values and ends in :meth:`_draw_proxy`.
    """

    ctx = None
    prog = None
    last_proxy: str | None = None
    _targets: Targets | None = None

    def _init_proxy(self) -> None:
        self.vao = cube_vao(self.ctx, self.prog.program)
        # The full-screen proxy: 4 u-space points rewritten per frame (see camera.proxy_mode).
        self._quad_vbo = self.ctx.buffer(reserve=4 * 3 * 4)
        self._quad_vao = self.ctx.vertex_array(self.prog.program, [(self._quad_vbo, "3f", "pos")])

    def _targets_for(self, size) -> Targets:
        if self._targets is None or self._targets.size != tuple(size):
            if self._targets is not None:
                self._targets.release()
            self._targets = Targets(self.ctx, size, float_attachments=2)
        return self._targets

    def draw(self, camera: cam.Camera, size, settings: TraceSettings, viewport=None) -> None:
        raise NotImplementedError

    def _draw_proxy(self, camera: cam.Camera, origin, size: float) -> None:
        """Depth state and the draw of the cube ``origin``..``origin + size`` (or a screen quad) for ``camera``."""
        ctx = self.ctx
        ctx.enable(ctx.DEPTH_TEST)
        ctx.depth_func = "<="  # kept misses write depth 1.0 over the cleared 1.0
        ctx.disable(ctx.BLEND)
        proxy = cam.proxy_mode(camera, origin, size)
        self.last_proxy = proxy
        if proxy == "screen":
            ctx.disable(ctx.CULL_FACE)
            self._quad_vbo.write(cam.screen_quad_u(camera, origin, size).tobytes())
            self._quad_vao.render(ctx.TRIANGLE_STRIP)
            return
        ctx.enable(ctx.CULL_FACE)
        # A mirroring camera flips screen winding; det(u_to_clip) < 0 for ordinary right-handed cameras.
        u2c = cam.u_to_clip(camera, origin, size)
        ctx.front_face = "ccw" if np.linalg.det(u2c) < 0 else "cw"
        ctx.cull_face = "back" if proxy == "front" else "front"
        self.vao.render()
        ctx.disable(ctx.CULL_FACE)

    def render(self, camera: cam.Camera, size=(256, 256), settings: TraceSettings | None = None,
               timing_repeats: int = 0) -> TraceImage:
        """Trace one frame and read it back.

        Args:
            size: (width, height) in pixels.
            settings: tracer settings (``keep_misses`` is forced on for the statistics).
            timing_repeats: extra timed draws; the median goes to ``gpu_seconds``
                (0: a single draw, still timed).
        """
        size = check_size(size)
        settings = settings or TraceSettings()
        if not settings.keep_misses:
            settings = TraceSettings(**{**settings.__dict__, "keep_misses": True})
        targets = self._targets_for(size)
        times = []
        for _ in range(1 + max(int(timing_repeats), 0)):
            targets.use_and_clear()
            times.append(self._timed_draw(camera, size, settings))
        return TraceImage(
            color=targets.read_color(),
            stats=targets.read_float(0),
            hit=targets.read_float(1),
            gpu_seconds=statistics.median(times) if times else None,
        )

    def _timed_draw(self, camera, size, settings) -> float:
        """Seconds from an idle GPU to the end of the draw (``finish()`` on both sides).

        Not a timer query: Mesa's llvmpipe ends GL_TIME_ELAPSED at submission,
        before the deferred rasterisation runs (measured 0.06 ms against 40 ms
        of real work), while finish()-bracketing is right on every driver.
        """
        self.ctx.finish()
        start = time.perf_counter()
        self.draw(camera, size, settings)
        self.ctx.finish()
        return time.perf_counter() - start

    def _release_frames(self) -> None:
        if self._targets is not None:
            self._targets.release()
        for obj in (self.vao, self._quad_vao, self._quad_vbo):
            obj.release()


class TraceRenderer(FrameRenderer):
    """Renders one ADF with the sphere tracer; textures are uploaded once, frames are cheap.

    Args:
        adf: the ADF.
        normals: ``gradient`` or ``smooth``; ``smooth`` packs the normal texture.
        pack: a ready GPU pack (default: ``adf_addon.gpu.pack(adf, normals=...)``).
        layout: the pack layout when packing here (``hash``, ``hash_opt``, ``grid``, ``brick``, ``auto``).
        ctx: a moderngl context (default: the process-wide EGL one).
        search_path: shader search path (default: the repository's ``shaders/``).
        specialise: compile the tracer for the pack's query paths only (``shading.query_paths``; same
            images, faster frames); False keeps every layout's path and normal format, chosen at run time.
    """

    def __init__(self, adf: ADF, normals: str = "gradient", pack=None, layout: str = "hash", ctx=None,
                 search_path=None, specialise: bool = True):
        self.ctx = ctx or get_context()
        self.adf = adf
        self.pack = pack if pack is not None else make_pack(adf, normals=normals == "smooth", layout=layout)
        # Compiled for the pack's query paths only (adf_addon.shading.query_paths); the sheet-leaf path is compiled
        # in only for an ADF that has sheet leaves (shading.interface.sheets_variant), specialised or not.
        defines = query_defines(self.pack.uniforms) if specialise else sheets_variant(self.pack.uniforms)
        self.prog = build_program(self.ctx, "trace", search_path, defines=defines)
        self.adf_tex = ADFTextures(self.ctx, adf, self.pack, self.prog.iface)
        self._init_proxy()

    def draw(self, camera: cam.Camera, size, settings: TraceSettings, viewport=None) -> None:
        """Issue the trace draw into the currently bound framebuffer (no clear, no read-back).

        This is the whole GPU-side frame: state, uniforms, one box draw.
        """
        w, h = size
        viewport = viewport or (0, 0, w, h)
        self.prog.set_uniforms({**self.adf_tex.uniforms, **trace_uniforms(camera, self.adf.origin, self.adf.size)})
        self.prog.set_block("params", trace_block(settings, camera, self.adf, viewport,
                                                  bounds=getattr(self.pack, "trace_bounds", None)))
        self.adf_tex.bind(self.prog.iface)
        self._draw_proxy(camera, self.adf.origin, self.adf.size)

    def release(self) -> None:
        self._release_frames()
        self.adf_tex.release()
        self.prog.release()
