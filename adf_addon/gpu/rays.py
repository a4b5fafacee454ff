"""Sphere tracing with the query model (Algorithm 4.1), to measure probes along real rays.

Rays start on a sphere around the domain and aim near its centre; each is cut
to the unit box, then marched ``t += safety * d`` with the resume level of the
previous query, exactly as the shader marches. Every query's probe count is
recorded, so the cost per query along rays can be compared between layouts.
"""

from __future__ import annotations

import numpy as np

from . import query_model

#: The seed's margin for surface ADFs (errors up to 10 % of the distance).
SAFETY = 0.9


def camera_rays(count: int, seed: int = 0, spread: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """(count, 3) origins on a sphere of radius 1.5 around the unit box's centre, and unit directions
    towards random points within ``spread`` of the centre (normalised coordinates)."""
    rng = np.random.default_rng(seed)
    centre = np.full(3, 0.5)
    o = rng.normal(size=(count, 3))
    o = centre + 1.5 * o / np.linalg.norm(o, axis=1, keepdims=True)
    target = centre + rng.uniform(-spread, spread, size=(count, 3))
    d = target - o
    return o, d / np.linalg.norm(d, axis=1, keepdims=True)


def _box_interval(o: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(t_near, t_far) of rays against [0, 1]^3 (t_near > t_far: a miss)."""
    with np.errstate(divide="ignore"):
        inv = 1.0 / d
    a, b = (0.0 - o) * inv, (1.0 - o) * inv
    return np.maximum(np.minimum(a, b).max(axis=1), 0.0), np.maximum(a, b).min(axis=1)


def trace(pack, size: float, origins: np.ndarray, dirs: np.ndarray, epsilon: float,
          max_steps: int = 128, start_level: int = 1) -> dict:
    """Sphere-trace rays in normalised coordinates.

    Args:
        size: the ADF cube edge (distances are mesh units; steps are ``d / size``).
        epsilon: hit tolerance in mesh units.

    Returns:
        dict with ``probes`` (Q,) int64 probes of every query made, ``hit`` (R,)
        bool, ``steps`` (R,) int64 queries per ray, ``points`` (R, 3) last points.
    """
    t, t_far = _box_interval(origins, dirs)
    alive = np.flatnonzero(t < t_far)
    level = np.full(len(origins), start_level, dtype=np.int64)
    steps = np.zeros(len(origins), dtype=np.int64)
    hit = np.zeros(len(origins), dtype=bool)
    probes = []
    for _ in range(max_steps):
        if not len(alive):
            break
        p = origins[alive] + t[alive, None] * dirs[alive]
        dist, res = query_model.distance(pack, p, level[alive], size)
        level[alive] = res.level
        steps[alive] += 1
        probes.append(res.probes)
        now_hit = dist < epsilon
        hit[alive[now_hit]] = True
        t[alive] += SAFETY * np.maximum(dist, 0.0) / size
        alive = alive[~now_hit & (t[alive] < t_far[alive])]
    points = origins + t[:, None] * dirs
    return {"probes": np.concatenate(probes) if probes else np.zeros(0, np.int64), "hit": hit, "steps": steps,
            "points": points}
