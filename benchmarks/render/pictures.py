"""Pictures of every view the preview offers, for the render benchmark's report.

One PNG per view, all from the same camera: shaded with the gradient normals,
shaded with the smooth normal texture (seed 4.4.2), the iteration heat map
(seed Fig. 4.3, capped rays red), the leaf levels, the normals, and the
octree wireframe (seed Fig. 4.1a). Files are ``render-<name>-<view>.png``.
"""

from __future__ import annotations

from pathlib import Path

#: picture name -> TraceSettings keyword arguments (``wire`` is drawn by the wire renderer instead).
PICTURES = {
    "shaded-gradient": {"mode": "shaded", "normals": "gradient"},
    "shaded-smooth": {"mode": "shaded", "normals": "smooth"},
    "iterations": {"mode": "iterations"},
    "levels": {"mode": "levels"},
    "normals": {"mode": "normals"},
    "wire": None,
}


def write_pictures(adf, camera, name: str, out_dir: Path, pixels: int) -> list[str]:
    """Write every picture of ``adf`` seen by ``camera``; returns the file names (relative to ``out_dir``)."""
    from adf_addon.gl.renderer import TraceRenderer
    from adf_addon.gl.wire import WireRenderer
    from adf_addon.shading.png import write_png
    from adf_addon.shading.trace_settings import TraceSettings

    size = (pixels, pixels)
    out_dir = Path(out_dir)
    written = []
    # One smooth-normal pack serves every traced picture (gradient normals ignore the normal texture).
    renderer = TraceRenderer(adf, normals="smooth", layout="grid")
    try:
        for picture, kwargs in PICTURES.items():
            if kwargs is None:
                continue
            img = renderer.render(camera, size, TraceSettings(**kwargs))
            written.append(_write(write_png, out_dir, name, picture, img.color))
    finally:
        renderer.release()
    wire = WireRenderer(adf)
    try:
        written.append(_write(write_png, out_dir, name, "wire", wire.render(camera, size)))
    finally:
        wire.release()
    return written


def _write(write_png, out_dir: Path, name: str, picture: str, rgba) -> str:
    file = f"render-{name}-{picture}.png"
    write_png(str(out_dir / file), rgba)
    return file
