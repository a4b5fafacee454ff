"""ADF builds as jobs that run in the caller's thread or a worker thread — no bpy.

The operator extracts the geometry on the main thread (bpy is not thread
safe), hands plain arrays to a :class:`BuildJob`, and writes the results back
on the main thread. The worker touches nothing but numpy/libigl, which release
the GIL for much of their work, so Blender's UI keeps drawing (with stalls of
at most ~0.15 s, see :class:`ResponsiveDistance`).

Cancelling sets an event that the core's progress callback checks; it raises
:class:`BuildCancelled` inside the worker, the core lets it propagate and
nothing half-built survives. A failed build of one object (an ADFError) is a
result with a message, not an exception, so the others still finish.
The thread, progress and cancel handover is :class:`.thread_job.ThreadJob`'s,
shared with the export job.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from ..core import Mesh, SignedDistance
from ..core.build import build, check_tree_budget
from ..core.errors import ADFError
from ..core.params import BuildParams
from ..core.rebuild import refine
from ..core.stats import measure_error, summary
from ..planning import planned_build
from ..planning.progressive import StopRefining, progressive_build
from ..planning.view_ceiling import projected_error
from .settings import BuildSettings
from .thread_job import ThreadJob

#: Where each phase sits on a task's progress bar. The core reports a
#: fraction per phase ("build", then "assemble"), so they are mapped here.
_CORE_PHASES = {"build": (0.0, 0.85), "assemble": (0.85, 0.9)}
_MEASURE_AT = 0.9
_PACK_AT = 0.96


class ResponsiveDistance(SignedDistance):
    """The core's oracle, queried in small slices so the UI thread keeps running.

    Measured (2 cores, Stanford bunny, level 8): with the core's 262,144-point
    calls the main thread stalled up to 0.45 s at a time while the worker ran
    (libigl keeps the GIL for part of each call), with 32,768-point slices at
    most 0.15 s, at the same total time. Slices also make Esc take effect
    sooner, since progress (and so cancellation) is checked after each one.
    """

    slice_points = 32_768

    def signed(self, points, progress=None):
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.empty(len(pts), dtype=np.float64)
        for start in range(0, len(pts), self.slice_points):
            part = pts[start:start + self.slice_points]
            out[start:start + len(part)] = super().signed(part)
            if progress is not None:
                progress(start + len(part), len(pts))
        return out


def _core_progress(progress):
    def report(phase, fraction):
        lo, hi = _CORE_PHASES.get(phase, (0.0, _MEASURE_AT))
        progress(phase, lo + (hi - lo) * fraction)
    return report


class BuildCancelled(Exception):
    """Raised inside a build when the user cancelled it."""


@dataclass
class BuildTask:
    """One mesh to build: plain data captured on the main thread.

    Attributes:
        name: the mesh data-block's name (to find it again and for messages).
        vertices: (V, 3) float32 object-space positions of the evaluated mesh.
        triangles: (T, 3) int32 loop-triangle vertex indices.
        settings: what to build.
        geometry_hash, source_hash: see :mod:`.settings`.
        error_points: random points for the error measurement (0: skip).
        pack_fn: ``pack_fn(adf, normals=bool)`` -> GPU pack, or None.
        progressive: build coarse to fine (:mod:`adf_addon.planning.progressive`), handing each
            landed level (packed) to the job's ``on_level`` so the overlay can draw it at once.
        ceiling: a level ceiling that varies with position (:mod:`adf_addon.core.ceiling`: Build ADFs
            for View); the ADF keeps its source then, so a later view can refine it.
        previous: an ADF of this very mesh and settings holding its source, built for another view:
            refined for ``ceiling`` (:func:`adf_addon.core.rebuild.refine`) instead of built.
        view: ``(camera, placements)`` of a view-varying ADF: its error is also measured as that camera
            sees it, point by point (``info["projected_error"]``: a band maximum times the nearest point's
            demand says nothing of an ADF whose far regions are meant to be coarser).
    """

    name: str
    vertices: np.ndarray
    triangles: np.ndarray
    settings: BuildSettings
    geometry_hash: str
    source_hash: str
    error_points: int = 0
    pack_fn: Callable | None = None
    progressive: bool = False
    ceiling: object | None = None
    previous: object | None = None
    view: tuple | None = None


@dataclass
class Landed:
    """One level of a progressive build, ready to draw: the task's mesh name, the level, the ADF and its pack."""

    name: str
    level: int
    max_level: int
    adf: object
    pack: object | None
    seconds: float


@dataclass
class BuildResult:
    task: BuildTask
    adf: object | None = None
    stats: dict | None = None
    pack: object | None = None
    error: str | None = None
    seconds: float = 0.0
    #: The task (mesh name) whose build this result shares: same geometry and settings, built once.
    copied_from: str | None = None


def run_task(task: BuildTask, progress: Callable[[str, float], None],
             on_level: Callable[[Landed], None] | None = None,
             stop_requested: Callable[[], bool] | None = None) -> BuildResult:
    """Build one task; ADFErrors become ``result.error``, BuildCancelled propagates.

    A progressive task hands each landed level to ``on_level`` (packed, when the task packs) and stops
    refining once ``stop_requested()`` is true, keeping the last landed level as its result.
    """
    t0 = time.perf_counter()
    try:
        mesh = Mesh.from_arrays(task.vertices, task.triangles)
        params = task.settings.params()
        check_tree_budget(len(mesh.faces), params)
        progress("distance tree", 0.0)
        distance = ResponsiveDistance(mesh)
        pack = None
        if task.progressive:
            adf, pack = _progressive(task, mesh, params, distance, progress, on_level, stop_requested, t0)
        elif task.ceiling is not None:
            adf = _for_view(task, mesh, params, distance, _core_progress(progress))
        else:
            adf = planned_build(mesh, params, progress=_core_progress(progress), distance=distance)
        if task.error_points:
            progress("measure error", _MEASURE_AT)
            adf.info["error"] = measure_error(adf, distance, n_points=task.error_points)
            if task.view is not None:
                camera, placements = task.view
                adf.info["projected_error"] = projected_error(adf, distance, camera, placements,
                                                              n_points=task.error_points)
        if task.pack_fn is not None and pack is None:
            progress("GPU pack", _PACK_AT)
            pack = task.pack_fn(adf, normals=task.settings.normals)
        stats = summary(adf)
        progress("done", 1.0)
    except ADFError as exc:
        return BuildResult(task, error=str(exc), seconds=time.perf_counter() - t0)
    return BuildResult(task, adf=adf, stats=stats, pack=pack, seconds=time.perf_counter() - t0)


def _for_view(task, mesh, params, distance, progress):
    """A view-varying ADF: the previous view's refined where it can be (same mesh, lattice, threshold), else built.

    Any other setting changed since (kind, padding, sheet thickness, budget…) makes it a build: a refinement
    keeps the previous ADF's settings.
    """
    previous = task.previous
    if previous is not None and replace(BuildParams(**previous.params), max_level=params.max_level) == params:
        return refine(previous, task.ceiling, progress=progress, distance=distance, error=params.error)
    return build(mesh, params, progress=progress, distance=distance, ceiling=task.ceiling, keep_source=True)


def _progressive(task, mesh, params, distance, progress, on_level, stop_requested, t0):
    """``(adf, pack)``: the task built level by level, each landing packed and handed over."""
    landed = {"pack": None}

    def level_done(level, adf, seconds):
        pack = task.pack_fn(adf, normals=task.settings.normals) if task.pack_fn is not None else None
        landed["pack"] = pack
        if on_level is not None:
            last = adf.info["progressive"]["levels"][-1]  # the planned level when a target was given
            on_level(Landed(task.name, level, last, adf, pack, time.perf_counter() - t0))
        if stop_requested is not None and stop_requested():
            raise StopRefining

    # One bar over the whole schedule: the phases' own ranges would run backwards from level to level.
    adf = progressive_build(mesh, params, level_done, progress=lambda phase, f: progress(phase, _MEASURE_AT * f),
                            distance=distance)
    return adf, landed["pack"]


@dataclass
class BuildJob(ThreadJob):
    """Tasks built one after another, synchronously (:meth:`run`) or in a thread (:meth:`start`)."""

    cancelled_error = BuildCancelled
    thread_name = "adf-build"

    tasks: list
    results: list = field(default_factory=list)
    #: Levels of progressive tasks that landed and were not yet taken (:meth:`take_landed`, main thread).
    landed: deque = field(default_factory=deque)
    #: Called with each :class:`Landed` in the building thread too (synchronous runs draw it at once).
    on_level: Callable | None = None
    #: Build each distinct (geometry, settings) source hash once and hand its ADF to the other tasks with it
    #: (off: every task builds, as before; the batch benchmark compares the two).
    share_identical: bool = True
    _stop: threading.Event = field(default_factory=threading.Event, init=False, repr=False, compare=False)

    def stop_refining(self) -> None:
        """Keep the levels built so far: each progressive task ends at its next landed level."""
        self._stop.set()

    @property
    def stop_requested(self) -> bool:
        return self._stop.is_set()

    def take_landed(self) -> list:
        """The levels landed since the last call, oldest first."""
        out = []
        while self.landed:
            out.append(self.landed.popleft())
        return out

    def _level(self, landed: Landed) -> None:
        self.landed.append(landed)
        if self.on_level is not None:
            self.on_level(landed)

    def run(self, progress: Callable[[str, float], None] | None = None) -> list:
        """Build every task in this thread; returns the results (empty when cancelled).

        ``progress(phase, fraction of the whole job)`` may raise
        :class:`BuildCancelled` to stop, as :meth:`cancel` does from another thread.
        """
        self.results = []
        built = {}  # source hash -> the result of the first task with it
        n = max(len(self.tasks), 1)
        try:
            for i, task in enumerate(self.tasks):
                def report(phase, f, i=i, task=task):
                    self._progress(f"{task.name}: {phase}", (i + f) / n)
                    if progress is not None:
                        progress(self.phase, self.fraction)

                first = built.get(task.source_hash) if self.share_identical else None
                if first is not None and first.error is None:
                    # The same geometry and settings (Shift+D copies, primitives added twice): the same ADF.
                    report("same as " + first.task.name, 1.0)
                    self.results.append(BuildResult(task, adf=first.adf, stats=first.stats, pack=first.pack,
                                                    copied_from=first.task.name))
                    continue
                result = run_task(task, report, on_level=self._level, stop_requested=lambda: self.stop_requested)
                built.setdefault(task.source_hash, result)
                self.results.append(result)
        except BuildCancelled:
            self.cancelled = True
            self.results = []
        return self.results

    def _drop_result(self) -> None:
        self.results = []


@dataclass
class CallJob(ThreadJob):
    """One function run in a worker thread, e.g. the view planning before a build (no bpy in ``fn``).

    ``fn(progress)`` gets a ``progress(phase, fraction)`` callback that raises
    :class:`BuildCancelled` once :meth:`cancel` was called, so the function
    stops at its next report; its return value lands in :attr:`result`, an
    unexpected exception in :attr:`exception` (the main thread reports it).
    """

    cancelled_error = BuildCancelled
    thread_name = "adf-plan"

    fn: Callable
    result: object = None

    def run(self):
        """Call ``fn`` in this thread (what the worker does); returns its result (None when cancelled)."""
        try:
            self.result = self.fn(self._progress)
        except BuildCancelled:
            self.cancelled, self.result = True, None
        return self.result
