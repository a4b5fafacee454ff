"""Flat outlines at z = 0 and how far their traced rim lies from the true one (issue 26's figures).

    python -m benchmarks.sheets.outlines [--quick] [--out DIR]

The generated outlines of the issue — a 5-pointed star, a disc with a notch,
a thin 20:1 strip — and the rotated-and-applied Blender *Plane*, each built
at the default settings (level-8 surface, default threshold and shell),
traced at 384² from three views and compared with the rasterised mesh from
the same camera:

* silhouette IoU of the traced ADF against the raster;
* the rim distance: for every *rim pixel* of the traced picture (a hit pixel
  with a 4-neighbour that is not a hit), the distance from its hit point to
  the mesh's boundary edges, in finest cells (max and 99th percentile). An
  outline drawn where it is gives about 0; an outline eroded by a cell
  (the leaves beside the rim stay plain, see ``core/sheets.py``) about 1.

Writes ``sheet-outlines[-quick].json`` and ``.md`` into ``--out`` (default ``docs/benchmarks``).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from adf_addon.core.build import build
from adf_addon.core.distance import SignedDistance
from adf_addon.core.mesh import Mesh
from adf_addon.core.params import BuildParams
from adf_addon.shading import camera as cam

from ..common.provenance import git_revision, machine, versions
from ..common.report_files import write_report
from ..tradeoff.shapes import ROOT
from . import scenes

LEVEL = 8
#: The zoomed frames of the rim distance: this many finest cells wide, this many pixels (1/50 cell each; seen
#: from 12° above the plane a pixel spans 0.1 cell along the view there).
ZOOM_CELLS = 4.0
ZOOM_SIZE = (200, 200)
#: The views of every outline: elevation above its plane in degrees (90: straight down) and azimuth offset.
VIEWS = ((90.0, 0.0), (35.0, 20.0), (12.0, -40.0))


# ---------------------------------------------------------------- outlines
def _fan(outline: np.ndarray) -> Mesh:
    """A flat mesh at z = 0: the (n, 2) closed ``outline`` (counter-clockwise, star-shaped from its centroid) fanned."""
    n = len(outline)
    centre = outline.mean(axis=0)
    vertices = np.vstack([np.append(centre, 0.0), np.column_stack([outline, np.zeros(n)])])
    i = np.arange(n)
    faces = np.column_stack([np.zeros(n, np.int64), 1 + i, 1 + (i + 1) % n])
    return Mesh.from_arrays(vertices, faces)


def star(points: int = 5, outer: float = 1.0, inner: float = 0.4) -> Mesh:
    """A flat ``points``-pointed star at z = 0 (2·points fan triangles, as the issue's bmesh star)."""
    angle = np.pi / 2 + np.arange(2 * points) * np.pi / points
    radius = np.where(np.arange(2 * points) % 2 == 0, outer, inner)
    return _fan(np.column_stack([radius * np.cos(angle), radius * np.sin(angle)]))


def notched_disc(radius: float = 1.0, sections: int = 96, notch_deg: float = 30.0, depth: float = 0.5) -> Mesh:
    """A flat disc at z = 0 with a V notch cut ``depth`` into it around angle 0."""
    angle = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    r = np.full(sections, radius)
    off = np.abs((angle + np.pi) % (2 * np.pi) - np.pi)  # angular distance from 0
    half = math.radians(notch_deg) / 2
    inside = off < half
    r[inside] = radius - depth * (1.0 - off[inside] / half)
    return _fan(np.column_stack([r * np.cos(angle), r * np.sin(angle)]))


def strip(length: float = 2.0, ratio: float = 20.0, segments: int = 20) -> Mesh:
    """A thin flat ``length`` x ``length / ratio`` strip at z = 0, ``segments`` quads along it."""
    width = length / ratio
    x = np.linspace(-length / 2, length / 2, segments + 1)
    vertices = np.concatenate([np.column_stack([x, np.full_like(x, -width / 2), np.zeros_like(x)]),
                               np.column_stack([x, np.full_like(x, width / 2), np.zeros_like(x)])])
    a = np.arange(segments)
    b, c, d = a + 1, a + segments + 2, a + segments + 1
    faces = np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return Mesh.from_arrays(vertices, faces)


OUTLINES = {
    "5-pointed star": star,
    "disc with a notch": notched_disc,
    "20:1 strip": strip,
    "Blender Plane, rotation (0.4, 0.2, 0) applied": scenes.rotated_plane,
}


# ------------------------------------------------------------------ metric
def boundary_edges(mesh: Mesh) -> np.ndarray:
    """(E, 2, 3) float64 end points of the edges used by exactly one triangle (the outline)."""
    f = mesh.faces
    edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    unique, counts = np.unique(edges, axis=0, return_counts=True)
    return mesh.vertices[unique[counts == 1]]


def distance_to_segments(points: np.ndarray, segments: np.ndarray, chunk: int = 4096) -> np.ndarray:
    """(N,) float64 distance of (N, 3) ``points`` to the nearest of (E, 2, 3) ``segments``."""
    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    length2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    out = np.empty(len(points))
    for start in range(0, len(points), chunk):
        p = points[start : start + chunk, None, :]
        t = np.clip(((p - a) * ab).sum(axis=2) / length2, 0.0, 1.0)
        q = a + t[..., None] * ab
        out[start : start + chunk] = np.sqrt(((p - q) ** 2).sum(axis=2)).min(axis=1)
    return out


def rim_pixels(hit: np.ndarray, outside: np.ndarray | None = None, border: bool = False) -> np.ndarray:
    """(H, W) bool: hit pixels with a 4-neighbour in ``outside`` (default: any pixel that is not a hit).

    ``border``: does the image border count as outside? (Not by default: where a shape leaves the frame
    the border is no outline.)
    """
    outside = ~hit if outside is None else outside
    padded = np.pad(outside, 1, constant_values=border)
    touches = padded[:-2, 1:-1] | padded[2:, 1:-1] | padded[1:-1, :-2] | padded[1:-1, 2:]
    return hit & touches


def exterior(hit: np.ndarray) -> np.ndarray:
    """(H, W) bool: the pixels that are not hits and connect (4-neighbours) to the image border.

    The other non-hit pixels are holes inside the drawn shape (rays that slipped through the sheet);
    they are counted apart, so the rim distance measures the outline.
    """
    from scipy import ndimage

    labels, _ = ndimage.label(~hit)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    return np.isin(labels, border[border > 0])


def outline_camera(mesh: Mesh, elevation_deg: float, azimuth_deg: float, distance: float = 4.0) -> cam.Camera:
    """A perspective camera looking at the flat mesh's centre from ``elevation_deg`` above its plane."""
    centre, n, t = scenes.plane_frame(mesh)
    s = np.cross(n, t)
    az, e = math.radians(azimuth_deg), math.radians(elevation_deg)
    horizontal = math.cos(az) * t + math.sin(az) * s
    up = horizontal if elevation_deg >= 89.0 else n  # looking straight down, "up" must not be the view axis
    eye = centre + distance * (math.cos(e) * horizontal + math.sin(e) * n)
    return cam.Camera(cam.look_at(eye, centre, up), cam.perspective(35.0, 1.0, 0.5, 10.0))


def outline_spots(mesh: Mesh, count: int = 24) -> np.ndarray:
    """(k, 3) points of the outline to look at closely: its vertices (where the interpolated outline bends,
    so where it is worst) and its edges' midpoints, ``count`` of each at most, evenly spread."""
    edges = boundary_edges(mesh)
    vertices = np.unique(edges.reshape(-1, 3), axis=0)
    midpoints = edges.mean(axis=1)
    pick = [a[np.linspace(0, len(a) - 1, min(count, len(a))).round().astype(int)] for a in (vertices, midpoints)]
    return np.concatenate(pick)


def close_camera(camera: cam.Camera, spot: np.ndarray, width: float) -> tuple[cam.Camera, np.ndarray]:
    """``(camera, eye)``: a 35° perspective camera looking at ``spot`` from ``camera``'s eye direction, close
    enough that its frame is ``width`` mesh units wide there (near and far planes wide apart: a grazing frame
    sees the sheet far away)."""
    view = camera.view
    eye = -view[:3, :3].T @ view[:3, 3]
    d = eye - spot
    d /= np.linalg.norm(d)
    distance = 0.5 * width / math.tan(math.radians(17.5))
    origin = spot + distance * d
    close = cam.Camera(cam.look_at(origin, spot, view[1, :3]),
                       cam.perspective(35.0, 1.0, 0.02 * distance, 200.0 * distance))
    return close, origin


def zoomed_rim(tracer, adf, mesh: Mesh, camera: cam.Camera, spots: np.ndarray, size=ZOOM_SIZE,
               max_iter: int = 512) -> dict:
    """Where the drawn outline lies, to a small fraction of a cell: each spot traced from ``camera``'s eye
    direction in a frame :data:`ZOOM_CELLS` finest cells wide, the distance from every rim pixel's hit point
    to the mesh's boundary edges (finest cells). At 384² a pixel is most of a cell (more along the view at a
    grazing angle), so the full frame's rim distance measures the pixels, not the outline."""
    from adf_addon.shading.trace_settings import TraceSettings

    centre, normal, _ = scenes.plane_frame(mesh)
    h = adf.finest_cell
    edges = boundary_edges(mesh)
    at_hit, on_plane = [], []
    for spot in spots:
        zoom, origin = close_camera(camera, spot, ZOOM_CELLS * h)
        img = tracer.render(zoom, size, TraceSettings(max_iter=max_iter))
        rim = rim_pixels(img.hit_mask)
        if rim.any():
            points = adf.origin + img.hit[rim][:, :3].astype(np.float64) * adf.size
            # Only the outline near the spot: a grazing frame also sees far parts of the sheet, where a pixel
            # spans many cells along the view.
            points = points[np.linalg.norm(points - spot, axis=1) <= ZOOM_CELLS * h]
            at_hit.append(distance_to_segments(points, edges) / h)
            # The same ray where it meets the sheet's plane: the outline on screen. The drawn surface (the shell's
            # top, T + eps above the sheet) meets a grazing ray up to (T + eps) / tan(elevation) before it.
            ray = points - origin
            ray /= np.linalg.norm(ray, axis=1, keepdims=True)
            along = ((centre - points) @ normal) / np.where(np.abs(ray @ normal) > 1e-12, ray @ normal, 1e-12)
            on_plane.append(distance_to_segments(points + along[:, None] * ray, edges) / h)
    c = np.concatenate(at_hit) if at_hit else np.zeros(0)
    q = np.concatenate(on_plane) if on_plane else np.zeros(0)
    return {"zoom_spots": int(len(spots)), "zoom_rim_pixels": int(len(c)),
            "zoom_rim_max_cells": float(c.max()) if len(c) else None,
            "zoom_rim_p99_cells": float(np.percentile(c, 99)) if len(c) else None,
            "zoom_outline_max_cells": float(q.max()) if len(q) else None,
            "zoom_outline_p99_cells": float(np.percentile(q, 99)) if len(q) else None}


def difference_picture(hit: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """(H, W, 4) uint8 of (H, W) masks (top row first, as the renderers read them back): both grey, only the
    raster red (missing), only the trace green (extra)."""
    rgba = np.zeros(hit.shape + (4,), np.uint8)
    rgba[..., 3] = 255
    rgba[hit & reference, :3] = 205
    rgba[reference & ~hit, :3] = (230, 30, 30)
    rgba[hit & ~reference, :3] = (30, 200, 30)
    return rgba


def measure(adf, mesh: Mesh, camera: cam.Camera, size=scenes.SIZE, max_iter: int = 512, picture=None) -> dict:
    """IoU against the raster and the rim distance (finest cells) of ``adf`` traced from ``camera``; ``picture``:
    a path for :func:`difference_picture`."""
    from adf_addon.gl.metrics import iou

    img, ref = scenes.traced_and_raster(adf, mesh, camera, max_iter, size)
    if picture is not None:
        from adf_addon.shading.png import write_png

        write_png(str(picture), difference_picture(img.hit_mask, ref.mask))
    hit = img.hit_mask
    outside = exterior(hit)
    rim = rim_pixels(hit, outside)
    points = adf.origin + img.hit[rim][:, :3].astype(np.float64) * adf.size
    cells = distance_to_segments(points, boundary_edges(mesh)) / adf.finest_cell if len(points) else np.zeros(0)
    return {"iou": iou(hit, ref.mask), "mesh_pixels": int(ref.mask.sum()), "adf_pixels": int(hit.sum()),
            "missing_pixels": int((ref.mask & ~hit).sum()), "extra_pixels": int((hit & ~ref.mask).sum()),
            "hole_pixels": int((~hit & ~outside).sum()) - int((~ref.mask & ~exterior(ref.mask)).sum()),
            "rim_pixels": int(rim.sum()),
            "rim_max_cells": float(cells.max()) if len(cells) else None,
            "rim_p99_cells": float(np.percentile(cells, 99)) if len(cells) else None,
            "rim_median_cells": float(np.median(cells)) if len(cells) else None}


#: Extra views of one outline: the issue's grazing figure for the Plane (3° above its plane).
EXTRA_VIEWS = {"Blender Plane, rotation (0.4, 0.2, 0) applied": ((3.0, 0.0),)}
#: Issue 26's bars: IoU against the raster (the Plane's own, and at 3°), and the drawn outline's distance.
BAR_IOU, BAR_IOU_PLANE, BAR_IOU_GRAZING, BAR_OUTLINE_CELLS = 0.99, 0.995, 0.98, 0.25


def bar_of(row: dict) -> float:
    """The IoU bar of a row (see :data:`BAR_IOU`)."""
    if row["mesh"].startswith("Blender Plane"):
        return BAR_IOU_GRAZING if row["elevation"] < 10 else BAR_IOU_PLANE
    return BAR_IOU


#: The view each outline's picture is drawn from (the most grazing of :data:`VIEWS`).
PICTURE_VIEW = VIEWS[-1]


def slug(name: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in name.lower().split(",")[0]).strip("-").replace("--", "-")


def zoomed_picture(tracer, adf, mesh: Mesh, camera: cam.Camera, spot: np.ndarray, path, cells: float = 6.0) -> None:
    """A close look at ``spot`` of the outline from ``camera``'s eye (``cells`` finest cells wide, 256²): the traced
    sheet grey, the mesh's outline drawn over it in red (its boundary edges projected)."""
    from adf_addon.shading.png import write_png
    from adf_addon.shading.trace_settings import TraceSettings

    zoom, _ = close_camera(camera, spot, cells * adf.finest_cell)
    size = (256, 256)
    img = tracer.render(zoom, size, TraceSettings(max_iter=512))
    rgba = np.zeros((size[1], size[0], 4), np.uint8)
    rgba[..., 3] = 255
    rgba[img.hit_mask, :3] = 205
    # The true outline: points along the boundary edges projected with the same camera.
    edges = boundary_edges(mesh)
    s = np.linspace(0.0, 1.0, 4000)[:, None, None]
    pts = (edges[None, :, 0] * (1 - s) + edges[None, :, 1] * s).reshape(-1, 3)
    clip = np.c_[pts, np.ones(len(pts))] @ (zoom.projection @ zoom.view).T
    ok = clip[:, 3] > 0
    ndc = clip[ok, :2] / clip[ok, 3:4]
    px = np.floor((ndc + 1) * 0.5 * np.array(size)).astype(int)
    inside = (px >= 0).all(axis=1) & (px < np.array(size)).all(axis=1)
    rgba[size[1] - 1 - px[inside, 1], px[inside, 0], :3] = (230, 30, 30)  # NDC y points up, rows go down
    write_png(str(path), rgba)


def rows(level: int, quick: bool, pictures=None) -> list[dict]:
    """The table's rows; ``pictures``: a folder for each outline's difference picture from :data:`PICTURE_VIEW`
    (and a close look at the star's tip)."""
    from adf_addon.gl.renderer import TraceRenderer

    out = []
    names = list(OUTLINES)[:1] if quick else list(OUTLINES)
    for name in names:
        mesh = OUTLINES[name]()
        t0 = time.perf_counter()
        adf = build(mesh, BuildParams(kind="surface", max_level=level), distance=SignedDistance(mesh))
        seconds = time.perf_counter() - t0
        spots = outline_spots(mesh, 8 if quick else 24)
        tracer = TraceRenderer(adf)
        try:
            views = VIEWS[:1] if quick else VIEWS + EXTRA_VIEWS.get(name, ())
            for elevation, azimuth in views:
                camera = outline_camera(mesh, elevation, azimuth)
                picture = None
                if pictures is not None and (elevation, azimuth) == PICTURE_VIEW:
                    picture = Path(pictures) / f"sheet-outlines-{slug(name)}.png"
                if pictures is not None and (elevation, azimuth) == VIEWS[0] and name == "5-pointed star":
                    zoomed_picture(tracer, adf, mesh, camera, mesh.vertices[1],
                                   Path(pictures) / "sheet-outlines-star-tip.png")
                r = measure(adf, mesh, camera, picture=picture)
                r.update(zoomed_rim(tracer, adf, mesh, camera, spots))
                row = {"mesh": name, "view": f"{elevation:g}° above, azimuth {azimuth:g}°", "elevation": elevation,
                       "azimuth": azimuth,
                       "level": level, "leaves": adf.leaf_count, "sheet_leaves": adf.sheet_count,
                       "rim_leaves": adf.rim_count, "build_seconds": seconds, **r}
                row["iou_bar"] = bar_of(row)
                out.append(row)
        finally:
            tracer.release()
    return out


def report(doc: dict) -> str:
    def g(x):
        return "—" if x is None else f"{x:.3g}"

    lines = [
        "# Sheet outlines: where the traced rim lies",
        "",
        f"Generated by `python -m benchmarks.sheets.outlines` (git {doc['git']}, {doc['machine'].get('cpus', '?')} "
        "cores; Mesa llvmpipe). "
        f"Level-{doc['level']} surface ADFs at the default settings, 384² frames, 512 iterations; IoU of the traced "
        "ADF against the rasterised mesh from the same camera (bar: issue 26's); *holes*: pixels inside the drawn "
        "shape left undrawn (beyond the mesh's own).",
        "",
        "*Outline*: where the drawn outline lies, in finest cells. At 384² a pixel is most of a cell (and several "
        "cells along the view from a grazing angle), so the outline is looked at closely: "
        f"{ZOOM_SIZE[0]}² frames {ZOOM_CELLS:g} cells wide ({ZOOM_CELLS / ZOOM_SIZE[0]:.2g} cell a pixel), centred "
        "on the outline's vertices and edge midpoints, from each view's eye. *Hit*: the largest distance from a rim "
        "pixel's hit point (a hit pixel beside a miss) to the mesh's boundary edges; *on screen*: the same ray where "
        "it meets the sheet's plane (the drawn surface can lie up to T + eps above the sheet, which a grazing ray "
        f"meets before the plane). Bar: {BAR_OUTLINE_CELLS} cell, for the generated outlines from the three views; "
        "from 3° above a close frame's pixel spans 0.38 cell along the view, which is what the Plane's 3° row "
        "measures (its bar is the IoU). The 384² columns *rim* give the same distance for the full frame's rim "
        "pixels, which measures its pixels.",
        "",
        "| mesh | view | leaves | sheet leaves | rim leaves | IoU | bar | mesh px | ADF px | missing px "
        "| extra px | holes px | outline max, hit (cells) | outline max, on screen | outline p99 | 384² rim max "
        "| 384² rim median |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    pictures = [] if doc.get("quick") else [r for r in doc["rows"] if (r["elevation"], r.get("azimuth")) ==
                                               (PICTURE_VIEW[0], PICTURE_VIEW[1])]
    for r in doc["rows"]:
        lines.append(f"| {r['mesh']} | {r['view']} | {r['leaves']} | {r['sheet_leaves']} | {r['rim_leaves']} | "
                     f"{r['iou']:.4f} | ≥ {r['iou_bar']} | {r['mesh_pixels']} | {r['adf_pixels']} | "
                     f"{r['missing_pixels']} | {r['extra_pixels']} | {r['hole_pixels']} | "
                     f"{g(r['zoom_rim_max_cells'])} | {g(r['zoom_outline_max_cells'])} | "
                     f"{g(r['zoom_outline_p99_cells'])} | {g(r['rim_max_cells'])} | {g(r['rim_median_cells'])} |")
    if pictures:
        lines += ["", f"## Pictures, {PICTURE_VIEW[0]:g}° above the plane", "",
                  "Traced against rasterised: grey both, red only the raster (missing), green only the trace "
                  "(extra).", ""]
        lines += [f"![{r['mesh']}](sheet-outlines-{slug(r['mesh'])}.png)" for r in pictures]
        lines += ["", f"A close look at the star's top tip from {VIEWS[0][0]:g}° above (6 finest cells wide): the "
                  "traced sheet grey, the mesh's outline in red.", "", "![star tip](sheet-outlines-star-tip.png)"]
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.sheets.outlines", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="level 6, the star from one view, 8 + 8 close looks "
                    "(run by the tests)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks"), help="folder for the .json/.md")
    args = ap.parse_args(argv)
    level = 6 if args.quick else LEVEL
    doc = {"git": git_revision(), "machine": machine(), "versions": versions(), "level": level, "quick": args.quick,
           "rows": rows(level, args.quick, None if args.quick else args.out)}
    write_report(args.out, "sheet-outlines-quick" if args.quick else "sheet-outlines", doc, report(doc))


if __name__ == "__main__":
    main()
