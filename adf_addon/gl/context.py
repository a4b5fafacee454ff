"""One standalone OpenGL context per process (EGL, no window, no display).

EGL works headless on Mesa (llvmpipe) and on NVIDIA drivers alike; set
``ADF_GL_BACKEND`` to another glcontext backend name (or ``default``) to
override it.
"""

from __future__ import annotations

import os

from ..core.errors import ADFError

#: GLSL 3.30 core is all the shaders need.
REQUIRED_GL = 330
_context = None


class GLContextError(ADFError):
    """No usable OpenGL context could be created (no EGL, no driver, too old)."""


def get_context():
    """The process-wide ``moderngl.Context`` (created on first use).

    Raises:
        GLContextError: with the driver's reason, when no GL 3.3 context exists.
    """
    global _context
    if _context is None:
        try:
            import moderngl
        except ImportError as exc:
            raise GLContextError(f"moderngl is not installed ({exc})") from None
        backend = os.environ.get("ADF_GL_BACKEND", "egl")
        kwargs = {} if backend == "default" else {"backend": backend}
        try:
            _context = moderngl.create_standalone_context(require=REQUIRED_GL, **kwargs)
        except Exception as exc:  # glcontext raises bare Exceptions with the EGL reason
            raise GLContextError(f"cannot create an OpenGL {REQUIRED_GL // 100}.{REQUIRED_GL % 100 // 10} "
                                 f"context through {backend}: {exc}") from None
    return _context


def describe(ctx=None) -> dict:
    """Renderer, version and vendor strings of the context (for reports)."""
    ctx = ctx or get_context()
    info = ctx.info
    return {"renderer": info.get("GL_RENDERER"), "version": info.get("GL_VERSION"), "vendor": info.get("GL_VENDOR")}
