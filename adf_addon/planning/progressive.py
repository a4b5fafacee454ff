"""Progressive builds: a coarse ADF almost at once, then finer ones, each handed over as it lands.

The levels of :func:`schedule` (the first at ``FIRST_LEVEL``, then every ``STEP`` levels, the last at
the requested level) land in order, all from one
:class:`~adf_addon.core.distance.SignedDistance` (the trees are built once):

* the first is a small build of its own at that max level, without sheet shells (their detection
  costs two winding numbers per triangle, most of the bunny's first picture);
* the others come from one build at the requested level: the builder hands over its octree as it
  reaches each level in between (``build(..., on_snapshot=...)``: that level's cells as leaves, no
  query made twice), and ends with the plain build at the requested settings, bit for bit.

So the previews cost the first level's build and the snapshots' assembly (``tests/test_progressive.py``
bounds the queries they add).

Each landed level goes to ``on_level(level, adf, seconds)``, which may raise
:class:`StopRefining` to keep what has landed (the last ADF is returned) or
any other exception to cancel (it propagates: nothing is returned).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable

from ..core.adf import ADF
from ..core.build import ProgressFn, build
from ..core.distance import SignedDistance
from ..core.errors import ParameterError
from ..core.mesh import Mesh
from ..core.params import BuildParams
from .target import plan

#: The first level drawn (its level-4 build after the tree, sheets skipped: measured below 0.1 s on the bunny).
FIRST_LEVEL = 4
#: Levels between landings: 2 keeps the coarse builds' share near 1/16 of the last (1 would be ~1/3).
STEP = 2


class StopRefining(Exception):
    """Raised by an ``on_level`` callback: keep the levels built so far, build no finer one."""


def schedule(max_level: int, first: int = FIRST_LEVEL, step: int = STEP) -> list[int]:
    """The max levels of the successive builds, ending at ``max_level`` (``[max_level]`` when it is <= first)."""
    if step < 1:
        raise ParameterError(f"progressive step must be >= 1, got {step}")
    if max_level <= first:
        return [max_level]
    levels = list(range(first, max_level, step))
    return levels + [max_level]


def progressive_build(
    mesh: Mesh,
    params: BuildParams,
    on_level: Callable[[int, ADF, float], None],
    progress: ProgressFn | None = None,
    distance: SignedDistance | None = None,
    keep_source: bool = False,
) -> ADF:
    """Build ``mesh`` at each level of :func:`schedule` (``params.max_level`` last); returns the last landed ADF.

    A ``target_error`` is planned into a max level and threshold first (:func:`.target.plan`, as
    :func:`adf_addon.planning.planned_build` does), and every landed ADF records the plan in
    ``info["plan"]``. ``progress(phase, fraction)`` covers the whole schedule, weighted by the levels'
    expected cost. ``keep_source`` as for :func:`.build` (every landed level keeps it).
    """
    if distance is None:
        distance = SignedDistance(mesh)
    plan_info = None
    if params.target_error is not None:
        params, plan_info = plan(mesh, params, distance)
    levels = schedule(params.max_level)
    t0 = time.perf_counter()
    landed = {"adf": None}

    def land(level, adf):
        adf.info["progressive"] = {"levels": levels, "landed": level}
        if plan_info is not None:
            adf.info["plan"] = plan_info
        landed["adf"] = adf
        on_level(level, adf, time.perf_counter() - t0)

    # The first picture: a small build of its own, without sheet shells (2-3 % of the last level's work).
    first = levels[0] if len(levels) > 1 else None
    first_share = 0.03 if first is not None else 0.0
    try:
        if first is not None:
            land(first, build(mesh, dataclasses.replace(params, max_level=first, thickness=0.0),
                              progress=_scaled(progress, 0.0, first_share), distance=distance))
        # Then the last level's build, handing over its octree as it reaches each level between (no query
        # twice): it is the plain build, bit for bit.
        adf = build(mesh, params, progress=_scaled(progress, first_share, 1.0), distance=distance,
                    keep_source=keep_source, on_snapshot=land, snapshots=tuple(levels[1:-1]))
        land(levels[-1], adf)
    except StopRefining:
        pass
    return landed["adf"]


def _scaled(progress, lo: float, hi: float):
    """``progress`` with each fraction mapped into [lo, hi] (or None)."""
    if progress is None:
        return None
    return lambda phase, fraction: progress(phase, lo + (hi - lo) * fraction)
