"""Refinement that varies across one object: the level ceiling a view needs, region by region.

:func:`.view.plan_view` gives each ADF one max level, the one its most demanding visible point needs; a
long object seen from one end is then built everywhere at the level of its nearest part. With
``vary=True`` it also asks this module for a :class:`~adf_addon.core.ceiling.LevelCeiling`: the build's
cube is cut into a ``2**GRID_LEVEL`` grid, and each grid cell gets the level its own demand needs.

* **Demand of a box.** The pixels per local unit the camera can give any point of the box, bounded
  from its 8 corners (for a perspective camera ``f * r_max / z_min**2``: the depth is linear, so its
  minimum is at a corner, and the distance convex, so its maximum is; orthographic: ``f``), times the
  placement's stretch, the largest over the placements sharing the ADF. A box reaching the eye plane
  gets the ADF's own max level.
* **Level of a box.** The shallowest level whose predicted error floor (:func:`.tradeoff_model.error_floor`,
  the same model the one-level plan reads) is within ``pixel_error / MARGIN / demand``, clamped to
  ``[min_level, max_level]``: the one-level plan's max level is the deepest, so no region is finer than
  the one-level plan, and the box holding the most demanding point gets it; no seen box goes below the
  coarsest probe level (level 5), as the one-level plan never does. When even the max level
  misses the pixel error (the Max Level setting caps it), every region is planned to the error on screen
  the max level predicts at the most demanding point: the far regions keep the near region's promise.
* **Out of view.** Boxes wholly outside the frustum (every corner beyond one clip plane) get
  ``min_level``: nothing of them is seen. Moving the camera there later refines them
  (:func:`adf_addon.core.rebuild.refine`), it does not rebuild the rest.
* **Threshold.** The one-level plan's, or the one the max level's own predicted error asks for
  (``threshold_for(MARGIN * floor(L))``) if that is tighter, rounded down to a half octave
  (``2**(k/2)``): a threshold that moves with every camera move would make every new view a rebuild,
  while one per half octave lets a new view with the same max level *refine* the stored ADF
  (:func:`adf_addon.core.rebuild.refine`) when the stored threshold is within a step below the one this
  view wants (:func:`view_thresholds`: then it keeps its own). Regions coarser than the deepest scale it
  (:meth:`adf_addon.core.ceiling.LevelCeiling.threshold_scale`).

The projected-error promise stays the one-level plan's: each region's error, predicted by the same model,
times its own demand, is within the pixel error. ``benchmarks/view_row`` measures it (:func:`projected_error`).
"""

from __future__ import annotations

import numpy as np

from ..core.build import cubic_domain
from ..core.ceiling import LevelCeiling
from . import tradeoff_model as tm
from .view_camera import ViewCamera

#: The ceiling's grid: 2**GRID_LEVEL cells along each side of the build's cube (32**3 boxes).
GRID_LEVEL = 5
#: Thresholds are rounded down to 2**(k / THRESHOLD_STEPS): at most 1.41x tighter than planned, and the
#: same for every view whose nearest demand stays within the same half octave.
THRESHOLD_STEPS = 2


def box_corners(origin: np.ndarray, size: float, grid_level: int) -> np.ndarray:
    """(n**3, 8, 3) float64 local corners of the grid's boxes, box index ``x * n * n + y * n + z``."""
    n = 1 << grid_level
    idx = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij"), axis=-1).reshape(-1, 3)
    offsets = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=np.float64)
    return origin + (idx[:, None, :] + offsets[None]) * (size / n)


def box_demand(corners: np.ndarray, world: np.ndarray, stretch: float, camera: ViewCamera) -> tuple[np.ndarray,
                                                                                                  np.ndarray]:
    """``(demand (B,), in_view (B,) bool)`` of boxes with local ``corners`` (B, 8, 3) under one placement.

    ``demand`` bounds the pixels per local unit anywhere in each box (``inf`` where a box reaches the eye
    plane); ``in_view`` is False only for boxes wholly beyond one plane of the frustum.
    """
    b = len(corners)
    w = corners.reshape(-1, 3) @ world[:3, :3].T + world[:3, 3]
    c = camera.clip(w).reshape(b, 8, 4)
    cw = c[..., 3]
    out = np.zeros(b, dtype=bool)
    for axis in range(3):
        out |= np.all(c[..., axis] < -cw, axis=1) | np.all(c[..., axis] > cw, axis=1)
    q = camera.eye_space(w).reshape(b, 8, 3)
    if camera.is_perspective:
        z = -q[..., 2]
        out |= np.all(z <= 0, axis=1)
        z_min = z.min(axis=1)
        r_max = np.linalg.norm(q, axis=2).max(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            demand = np.where(z_min > 0, camera.focal_px * r_max / np.maximum(z_min, 1e-300) ** 2, np.inf)
    else:
        demand = np.full(b, camera.focal_px)
    return demand * stretch, ~out


def view_thresholds(probe: tm.Probe, max_level: int, planned: float) -> tuple[float, float, float]:
    """``(threshold, low, high)`` of a view-varying ADF of ``max_level`` whose one-level plan asks for ``planned``:
    the threshold it is built with, and the range ``(low, high]`` of thresholds that serve this view as well
    (at most ``high``, the one wanted, and at most a step tighter): a stored ADF built with one of those is
    refined with its own threshold rather than rebuilt with a new one."""
    high = min(float(planned), tm.threshold_for(tm.MARGIN * tm.error_floor(probe, max_level)))
    if not high > 0:
        return high, high, high
    rounded = float(2.0 ** (np.floor(THRESHOLD_STEPS * np.log2(high)) / THRESHOLD_STEPS))
    return rounded, high * 2.0 ** (-1.0 / THRESHOLD_STEPS), high


def view_ceiling(mesh, placements, camera: ViewCamera, pixel_error: float, probe: tm.Probe, max_level: int,
                 min_level: int, padding: float, reference_demand: float,
                 grid_level: int = GRID_LEVEL) -> tuple[LevelCeiling, dict]:
    """The level ceiling ``camera`` needs over ``mesh``'s cube, and its facts (JSON-able).

    Args:
        mesh: the ADF's mesh (its cube is the build's: ``cubic_domain(mesh, padding)``).
        placements: ``(world (4, 4), stretch)`` of each placement sharing the ADF.
        probe: the mesh's trade-off probe; ``max_level``: the one-level plan's level (the deepest);
            ``min_level``: the level of boxes nothing visible needs finer.
        reference_demand: the one-level plan's pixels per local unit (at its most demanding point).

    Returns:
        ``(ceiling, facts)``; the ceiling's deepest level is ``max_level`` (the lattice depth).
    """
    origin, size = cubic_domain(mesh, padding)
    g = min(grid_level, max_level)
    corners = box_corners(origin, size, g)
    demand = np.zeros(len(corners))
    seen = np.zeros(len(corners), dtype=bool)
    for world, stretch in placements:
        d, v = box_demand(corners, world, stretch, camera)
        demand = np.maximum(demand, np.where(v, d, 0.0))
        seen |= v
    floors = np.array([tm.error_floor(probe, lv) for lv in range(max_level + 1)])
    # On screen, each box may have the error the one-level plan allows, or, when its max level cannot
    # reach the pixel error (a level ceiling), the error it predicts at its most demanding point.
    on_screen = max(pixel_error / tm.MARGIN, floors[max_level] * reference_demand)
    with np.errstate(divide="ignore"):
        allowed = on_screen / demand  # inf where nothing is seen
    # The shallowest level whose floor is within each box's allowance (max_level if none is).
    ok = floors[None, :] <= allowed[:, None]
    level = np.where(ok.any(axis=1), ok.argmax(axis=1), max_level)
    # Seen boxes never go below the coarsest probe level, as the one-level plan never does (coarser levels
    # are not measured, only extrapolated).
    level = np.maximum(level, min(tm.PROBE_LEVELS[0], max_level))
    level = np.clip(np.where(seen, level, min_level), min(min_level, max_level), max_level)
    n = 1 << g
    grid = level.reshape(n, n, n).astype(np.uint8)
    if grid.max() < max_level:
        # The most demanding point's box needs max_level (its demand is at least the point's): only a box
        # bound that misses it could leave the lattice deeper than any region; keep the lattice honest.
        grid[np.unravel_index(int(np.argmax(demand)), grid.shape)] = max_level
    ceiling = LevelCeiling(grid)
    facts = {**ceiling.summary(), "boxes_in_view": int(np.count_nonzero(seen)), "boxes": int(len(seen))}
    return ceiling, facts


def projected_error(adf, distance, camera: ViewCamera, placements, n_points: int = 50_000, seed: int = 0) -> dict:
    """The near-surface error of ``adf`` as each placement's camera sees it, point by point.

    ``n_points`` fresh area-weighted points within two finest cells of the surface
    (:func:`adf_addon.core.stats.near_surface_samples`); at each one in view, ``|adf - exact| * pixels per
    local unit there`` (the camera's own measure times the placement's stretch). Returns
    ``{"points", "max", "p99", "worst_at"}`` (``worst_at``: the local point).
    """
    from ..core.sampling import sample
    from ..core.sheets import field_of
    from ..core.stats import near_surface_samples

    pts, exact = near_surface_samples(field_of(adf, distance), 2.0 * adf.finest_cell, n_points,
                                      np.random.default_rng(seed), adf.origin, adf.size)
    err = np.abs(sample(adf, pts) - exact)
    px = np.zeros(len(pts))
    for world, stretch in placements:
        w = pts @ world[:3, :3].T + world[:3, 3]
        seen = camera.in_view(w)
        px = np.maximum(px, np.where(seen, err * camera.pixels_per_unit(w) * stretch, 0.0))
    i = int(np.argmax(px)) if len(px) else 0
    return {"points": int(np.count_nonzero(px > 0) if len(px) else 0), "max": float(px.max()) if len(px) else 0.0,
            "p99": float(np.percentile(px, 99)) if len(px) else 0.0,
            "worst_at": pts[i].tolist() if len(px) else None}


__all__ = ["GRID_LEVEL", "box_corners", "box_demand", "projected_error", "view_ceiling", "view_thresholds"]
