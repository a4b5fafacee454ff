"""Planning: requests ("this accuracy", later "this view") turned into explicit build settings.

The layer above the builder: :mod:`.tradeoff_model` predicts error and cost
from probe builds, :mod:`.target` turns a ``target_error`` into a max level and
threshold with it, and :func:`planned_build` is the one entry the CLI, the API
and the Blender operator call. ``core.build`` never imports this package, so
the probes (which are builds) make no import circle. Pure numpy; no bpy, no GL.
"""

from __future__ import annotations

import time

from ..core.adf import ADF
from ..core.build import ProgressFn, build
from ..core.distance import SignedDistance
from ..core.mesh import Mesh
from ..core.params import BuildParams
from .target import plan


def planned_build(
    mesh: Mesh,
    params: BuildParams | None = None,
    progress: ProgressFn | None = None,
    distance: SignedDistance | None = None,
    keep_source: bool = False,
) -> ADF:
    """Build ``mesh`` with ``params``, planning a ``target_error`` into settings first.

    Without a ``target_error`` this is :func:`core.build.build`. With one,
    :func:`.target.plan` picks the max level and threshold (two probe builds),
    the build runs with them, and ``info["plan"]`` records the prediction,
    ``info["seconds"]["plan"]`` its time (also counted in ``total``), and a
    warning is added when the target is predicted out of reach. ``keep_source`` as for
    :func:`core.build.build` (the planned settings are recorded, so the ADF can seed a rebuild).
    """
    params = params or BuildParams()
    if params.target_error is None:
        return build(mesh, params, progress=progress, distance=distance, keep_source=keep_source)
    if distance is None:
        distance = SignedDistance(mesh)
    t0 = time.perf_counter()
    if progress is not None:
        progress("plan", 0.0)
    resolved, plan_info = plan(mesh, params, distance)
    t_plan = time.perf_counter() - t0
    adf = build(mesh, resolved, progress=progress, distance=distance, keep_source=keep_source)
    info = adf.info
    info["plan"] = plan_info
    info["seconds"]["plan"] = t_plan
    info["seconds"]["total"] += t_plan
    if plan_info.get("meets_target") is False:
        info["warnings"].insert(
            0,
            f"target error {plan_info['target_error']:.3g} is predicted out of reach within max_level"
            f" {plan_info['max_level']} and {resolved.max_memory_mb:g} MiB: expect about"
            f" {plan_info['predicted_error']:.3g}",
        )
    return adf


__all__ = ["planned_build", "plan"]
