"""``render``: sphere-traced images of an ADF, headless (moderngl over EGL).

    python -m adf_addon render ADF.npz -o OUT.png [--size W H] [--view front|back|left|right|top|iso]
        [--camera JSON] [--ortho] [--mode shaded|iterations|levels|normals|wire] [--normals gradient|smooth]
        [--iso C] [--eps E] [--max-iter N] [--safety F] [--relax | --no-relax] [--omega W]
        [--layout grid|brick|hash|hash_opt]
        [--values u16|float32] [--reference MESH] [--repeat N] [--json]

:func:`register` adds the subcommand to the main parser; nothing here imports
GL until the command runs, so registering it is free. ``--json`` returns a
dict (the main prints it) with ``mean_iterations``, ``max_iterations``,
``hit_pixels``, ``capped_pixels``, ``frame_seconds``, ``mean_probes``, ``gpu_bytes`` (the textures of
the layout used) and, with
``--reference``, the silhouette IoU and depth error against the mesh.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from ..core.errors import ParameterError
from ..shading.trace_settings import DEFAULT_OMEGA, DEFAULT_RELAX  # pure Python: no GL at registration

VIEWS = ("front", "back", "left", "right", "top", "iso")
MODES = ("shaded", "iterations", "levels", "normals", "wire")


def register(subparsers):
    """Add the ``render`` subcommand to ``subparsers``; returns its parser (``func`` = :func:`render_command`)."""
    p = subparsers.add_parser("render", help="sphere-trace an ADF to a PNG (headless GL)")
    add_render_arguments(p)
    p.set_defaults(func=render_command)
    return p


def add_render_arguments(p) -> None:
    """The ``render`` options (also usable on any argparse parser)."""
    p.add_argument("adf", help="ADF .npz")
    p.add_argument("-o", "--output", required=True, help="output PNG (RGBA; alpha 0 where no ray hits)")
    p.add_argument("--size", nargs=2, type=int, default=(512, 512), metavar=("W", "H"),
                   help="pixels (default 512 512)")
    p.add_argument("--view", choices=VIEWS, default="iso", help="named view framing the ADF box (Blender axes, Z up)")
    p.add_argument("--camera", default=None,
                   help="JSON file or string {'view': 4x4, 'projection': 4x4} (OpenGL, row-major, mesh coordinates)")
    p.add_argument("--ortho", action="store_true", help="orthographic projection for --view")
    p.add_argument("--mode", choices=MODES, default="shaded",
                   help="shaded | iterations (Fig. 4.3 heat map, red = capped) | levels | normals | wire (octree)")
    p.add_argument("--normals", choices=("gradient", "smooth"), default="gradient",
                   help="gradient of the leaf's field, or the smooth normal texture (seed 4.4.2)")
    p.add_argument("--iso", type=float, default=0.0, help="iso-value c, mesh units (default 0)")
    p.add_argument("--eps", type=float, default=None,
                   help="hit tolerance on |d - c|, mesh units (default 0.05 finest cells)")
    p.add_argument("--max-iter", type=int, default=64, help="iteration cap (default 64)")
    p.add_argument("--safety", type=float, default=None,
                   help="step scale in (0, 1] (default 0.9 for surface ADFs, 1 for global/boundary)")
    p.add_argument("--relax", action=argparse.BooleanOptionalAction, default=DEFAULT_RELAX,
                   help="over-relaxed sphere tracing (Keinert et al. 2014; default on, --no-relax for plain steps)")
    p.add_argument("--omega", type=float, default=DEFAULT_OMEGA,
                   help=f"over-relaxation factor in [1, 2) (default {DEFAULT_OMEGA})")
    p.add_argument("--layout", choices=("hash", "hash_opt", "grid", "brick"), default="grid",
                   help="GPU pack layout (default grid, the fastest measured)")
    p.add_argument("--values", choices=("u16", "float32"), default="u16",
                   help="brick layout: 16-bit samples relative to each brick's range (default) or float32")
    p.add_argument("--reference", default=None,
                   help="mesh file rasterised with the same camera, written to the right of the ADF image")
    p.add_argument("--repeat", type=int, default=5, help="timed frames; frame_seconds is their median (default 5)")
    p.add_argument("--json", action="store_true", help="print metrics as JSON")


def add_gpu_sample_args(parser) -> None:
    """Add ``--gpu`` to a ``sample`` parser (the lead's main already declares it itself)."""
    parser.add_argument("--gpu", action="store_true", help="evaluate with the GLSL query on the GPU (moderngl)")


def render_command(args) -> dict | None:
    """Run ``render``; returns the metrics dict with ``--json`` (printed by the main), else None."""
    from ..core import storage
    from ..shading import camera as cam
    from ..shading.png import write_png
    from ..shading.trace_settings import TraceSettings

    size = _size(args.size)
    if args.repeat < 1 or args.repeat > 100:
        raise ParameterError(f"--repeat must be in 1..100, got {args.repeat}")
    _check_output(args.output)
    settings = TraceSettings(
        mode="shaded" if args.mode == "wire" else args.mode, normals=args.normals, iso=args.iso, eps=args.eps,
        max_iter=args.max_iter, safety=args.safety, relax=args.relax, omega=args.omega,
    )
    reference = _load_reference(args.reference)
    adf = storage.load(args.adf)
    if args.camera is not None:
        camera = cam.Camera.from_json(args.camera)
    else:
        camera = cam.frame_box(adf.origin, adf.size, args.view, aspect=size[0] / size[1], ortho=args.ortho)

    if args.mode == "wire":
        image, metrics = _render_wire(adf, camera, size)
    else:
        image, metrics = _render_trace(adf, camera, size, settings, args)
    if reference is not None:
        ref, ref_metrics = _render_reference(reference, adf, camera, size, metrics.pop("_hit", None))
        image = np.concatenate([image, ref], axis=1)
        metrics["reference"] = ref_metrics
    metrics.pop("_hit", None)
    write_png(args.output, image)
    metrics.update(output=os.fspath(args.output), width=size[0], height=size[1], mode=args.mode,
                   camera="json" if args.camera else args.view, perspective=camera.is_perspective)
    if args.json:
        return metrics
    hits = metrics.get("hit_pixels")
    print(f"wrote {args.output} ({size[0]}x{size[1]}{', ' + str(hits) + ' hit pixels' if hits is not None else ''})")
    return None


def _size(values) -> tuple[int, int]:
    from ..gl.renderer import check_size

    return check_size(values)


def _check_output(path: str) -> None:
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ParameterError(f"output folder does not exist: {folder}")
    if not path.lower().endswith(".png"):
        raise ParameterError(f"output must be a .png file, got {path}")


def _load_reference(path):
    if path is None:
        return None
    from ..core.mesh import Mesh

    return Mesh.from_file(path)


def _render_trace(adf, camera, size, settings, args):
    from ..gl.context import describe
    from ..gl.metrics import trace_metrics
    from ..gl.renderer import TraceRenderer
    from ..gpu import pack

    values = getattr(args, "values", "u16")
    packed = pack(adf, normals=settings.normals == "smooth", layout=args.layout,
                  **({"values": values} if args.layout == "brick" else {}))
    renderer = TraceRenderer(adf, normals=settings.normals, pack=packed)
    try:
        img = renderer.render(camera, size, settings, timing_repeats=args.repeat - 1)
    finally:
        renderer.release()
    metrics = trace_metrics(img.stats)
    metrics.update(
        frame_seconds=img.gpu_seconds, timing="median of finish()-bracketed draws", repeats=args.repeat,
        eps_effective=settings.eps_mesh(adf), step_scale=settings.step_scale(adf.kind),
        max_iter=settings.max_iter, iso=settings.iso, relax=settings.relax, normals=settings.normals,
        layout=args.layout, adf_kind=adf.kind, adf_max_level=adf.max_level, gl=describe(renderer.ctx),
        gpu_bytes=int(packed.bytes["total"]), gpu_bytes_per_leaf=packed.bytes["total"] / adf.leaf_count,
        gpu_bytes_per_texture={k: v for k, v in packed.bytes.items() if k != "total"},
    )
    if args.layout == "brick":
        metrics["values"] = values
    metrics["_hit"] = (img.hit_mask, img.hit)
    return img.color, metrics


def _render_wire(adf, camera, size):
    from ..gl.wire import WireRenderer

    wire = WireRenderer(adf)
    try:
        image = wire.render(camera, size)
        return image, {"wire_vertices": wire.vertex_count, "adf_kind": adf.kind, "adf_max_level": adf.max_level}
    finally:
        wire.release()


def _render_reference(mesh, adf, camera, size, traced):
    from ..gl.mesh_raster import MeshRasterizer
    from ..gl.metrics import depth_error, iou

    raster = MeshRasterizer(mesh.vertices, mesh.faces, adf.origin, adf.size)
    try:
        ref = raster.render(camera, size)
    finally:
        raster.release()
    out = {"mesh_pixels": int(ref.mask.sum()), "raster_seconds": ref.seconds}
    if traced is not None:
        mask, hit = traced
        out["silhouette_iou"] = iou(mask, ref.mask)
        err = depth_error(hit, ref.hit, mask & ref.mask, adf.size)
        out["depth_error"] = err
        out["depth_error_over_finest_cell"] = err["max"] / adf.finest_cell
    return ref.color, out
