"""Progressive builds: a coarse ADF almost at once, then finer ones, each handed over as it lands.

A schedule of ordinary builds at rising max levels (:func:`schedule`: the
first at ``FIRST_LEVEL``, then every ``STEP`` levels, the last at the
requested level), all sharing one :class:`~adf_addon.core.distance.SignedDistance`:
the distance trees are built once, and since a surface ADF has about four
times the cells per level, the coarse builds add little to the last one
(measured: 8-11 % of its exact distance queries at level 8 on the bunny,
Spot and Suzanne; ``tests/test_progressive.py`` bounds it). The final ADF is
the plain build at the requested settings, bit for bit.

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

#: The first level drawn (its level-4 build after the tree, measured: Suzanne 35 ms, Spot 47 ms, bunny 0.24 s).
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
    weights = [4.0 ** lv for lv in levels]  # a surface ADF's cells grow about 4x per level
    total, done = sum(weights), 0.0
    t0 = time.perf_counter()
    last = None
    for level, weight in zip(levels, weights, strict=True):
        def part(phase, fraction, lo=done, w=weight):
            if progress is not None:
                progress(phase, (lo + w * fraction) / total)

        adf = build(mesh, dataclasses.replace(params, max_level=level), progress=part, distance=distance,
                    keep_source=keep_source)
        done += weight
        last = adf
        adf.info["progressive"] = {"levels": levels, "landed": level}
        if plan_info is not None:
            adf.info["plan"] = plan_info
        try:
            on_level(level, adf, time.perf_counter() - t0)
        except StopRefining:
            break
    return last
