"""Numbers from traced frames (pure numpy, no GL): ray statistics, silhouettes, depth errors."""

from __future__ import annotations

import numpy as np

STATUS_HIT, STATUS_MISS, STATUS_CAPPED = 1, 2, 3
#: Pixels at most this far (Chebyshev) from the edge between hit and not-hit pixels form the silhouette band:
#: the grazing rays, where sphere tracing spends its steps (seed Fig. 4.2).
SILHOUETTE_BAND_PX = 2


def trace_metrics(stats: np.ndarray) -> dict:
    """Ray statistics of a frame's (H, W, 4) float32 ``stats`` target.

    ``mean_iterations`` averages over rays that hit (the quantity of the
    seed's Fig. 4.3); ``mean_iterations_traced`` and ``mean_probes`` over every
    ray that entered the box. Probes count hash/grid texel fetches, the normal
    evaluation included. The grazing rays are measured apart: ``*_silhouette``
    over the traced pixels of the silhouette band (:func:`silhouette_band`,
    hits and misses), ``mean_iterations_silhouette_hit`` over its hits and
    ``mean_iterations_interior`` over the hits outside it.
    """
    status = np.rint(stats[..., 3]).astype(np.int32)
    iterations, probes = stats[..., 0], stats[..., 1]
    traced, hit = status > 0, status == STATUS_HIT

    def mean(values, mask):
        return float(values[mask].mean()) if mask.any() else 0.0

    band = silhouette_band(hit)
    return {
        "pixels": int(status.size),
        "traced_pixels": int(traced.sum()),
        "hit_pixels": int(hit.sum()),
        "miss_pixels": int((status == STATUS_MISS).sum()),
        "capped_pixels": int((status == STATUS_CAPPED).sum()),
        "mean_iterations": mean(iterations, hit),
        "mean_iterations_traced": mean(iterations, traced),
        "max_iterations": int(iterations[traced].max()) if traced.any() else 0,
        "mean_probes": mean(probes, traced),
        # Grazing rays apart: the silhouette band (both sides of the edge) and the hits away from it.
        "silhouette_pixels": int((band & traced).sum()),
        "mean_iterations_silhouette": mean(iterations, band & traced),
        "mean_iterations_silhouette_hit": mean(iterations, band & hit),
        "capped_silhouette": int((band & (status == STATUS_CAPPED)).sum()),
        "mean_iterations_interior": mean(iterations, hit & ~band),
    }


def silhouette_band(hit: np.ndarray, width: int = SILHOUETTE_BAND_PX) -> np.ndarray:
    """(H, W) bool: pixels within ``width`` pixels (Chebyshev) of a pixel on the other side of the hit mask.

    Both the hits next to the silhouette and the non-hits next to it are in the band.
    """
    hit = np.asarray(hit, dtype=bool)
    h, w = hit.shape
    pad = np.pad(hit, width, mode="edge")
    any_hit = np.zeros_like(hit)
    all_hit = np.ones_like(hit)
    for dy in range(-width, width + 1):
        for dx in range(-width, width + 1):
            window = pad[width + dy:width + dy + h, width + dx:width + dx + w]
            any_hit |= window
            all_hit &= window
    return any_hit & ~all_hit


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two (H, W) bool masks (1.0 when both are empty)."""
    union = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / union) if union else 1.0


def depth_error(hit_a: np.ndarray, hit_b: np.ndarray, mask: np.ndarray, size: float) -> dict:
    """Distance between two frames' surface points where both hit, in mesh units.

    Args:
        hit_a, hit_b: (H, W, >=3) float32 u-space points (same camera, so the same ray per pixel).
        mask: (H, W) bool pixels to compare.
        size: the ADF cube edge (u → mesh units).
    """
    if not mask.any():
        return {"pixels": 0, "mean": 0.0, "p99": 0.0, "max": 0.0}
    d = np.linalg.norm(hit_a[mask][:, :3].astype(np.float64) - hit_b[mask][:, :3], axis=1) * size
    return {"pixels": int(mask.sum()), "mean": float(d.mean()), "p99": float(np.percentile(d, 99)),
            "max": float(d.max())}
