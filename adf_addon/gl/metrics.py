"""Numbers from traced frames (pure numpy, no GL): ray statistics, silhouettes, depth errors."""

from __future__ import annotations

import numpy as np

STATUS_HIT, STATUS_MISS, STATUS_CAPPED = 1, 2, 3


def trace_metrics(stats: np.ndarray) -> dict:
    """Ray statistics of a frame's (H, W, 4) float32 ``stats`` target.

    ``mean_iterations`` averages over rays that hit (the quantity of the
    seed's Fig. 4.3); ``mean_iterations_traced`` and ``mean_probes`` over every
    ray that entered the box. Probes count hash/grid texel fetches, the normal
    evaluation included.
    """
    status = np.rint(stats[..., 3]).astype(np.int32)
    iterations, probes = stats[..., 0], stats[..., 1]
    traced, hit = status > 0, status == STATUS_HIT

    def mean(values, mask):
        return float(values[mask].mean()) if mask.any() else 0.0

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
    }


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
