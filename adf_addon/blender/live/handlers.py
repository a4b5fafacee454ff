"""Live mode's bpy glue: handlers mark live meshes as changed, a timer rebuilds them in the background.

* ``depsgraph_update_post``: a live mesh whose evaluated geometry changed (edit mode, sculpt, a modifier,
  a driver) is marked; so is every live mesh on a frame change (a deforming mesh can be scrubbed) and
  after undo or redo (the geometry may be an earlier one). Marking is cheap: nothing is read.
* :func:`tick`, a persistent timer, on the main thread: writes finished jobs' ADFs into the mesh (the
  overlay draws them at its next redraw; until then it shows the previous ADF), then, for a mesh quiet
  for the debounce, reads its evaluated triangles and either finds it up to date, finds the ADF of that
  very geometry in the session's history (what undo brings back: written at once, no build), or starts
  a worker job — at most one start per tick, so a tick stays short (the background case measures it).
* Disabling the add-on (:func:`stop`, from unregister) and loading a file (``load_pre``) cancel the
  workers and wait for them; nothing is written after that.
"""

from __future__ import annotations

import time
import traceback

import bpy
from bpy.app.handlers import persistent

from ...core.errors import StorageError
from .. import status, store
from ..geometry import evaluated_triangles, updated_originals
from ..operators import gpu_pack_function, write_result
from ..prefs import get_prefs
from ..settings import geometry_hash, source_hash
from .session import SESSION, LiveJob

#: Seconds between ticks of the timer.
INTERVAL = 0.05
#: Wall-clock and main-thread CPU seconds of recent ticks (the tests read them; the wall time also holds
#: whatever the OS gave other threads and processes meanwhile).
TICK_SECONDS: list = []
TICK_CPU_SECONDS: list = []


def _is_live(mesh) -> bool:
    """Live mode rebuilds this mesh's ADF after edits: on, local, and not holding a stack's bake (which no
    edit of the mesh may overwrite)."""
    settings = getattr(mesh, "adf_build", None)
    return bool(settings is not None and settings.live and mesh.library is None) and not store.holds_bake(mesh)


@persistent
def on_depsgraph_update(scene, depsgraph):
    for original in updated_originals(depsgraph):
        mesh = original.data if isinstance(original, bpy.types.Object) and original.type == "MESH" else original
        if isinstance(mesh, bpy.types.Mesh) and _is_live(mesh):
            SESSION.mark(mesh.name)


@persistent
def mark_all_live(*_args):
    """Frame change, undo, redo: every live mesh may have a new (or an earlier) geometry."""
    for mesh in bpy.data.meshes:
        if _is_live(mesh):
            SESSION.mark(mesh.name)


@persistent
def on_load_pre(*_args):
    SESSION.stop_all()


def _object_of(mesh):
    """A mesh object showing ``mesh`` in the current view layer (the evaluated geometry is per object)."""
    layer = bpy.context.view_layer
    for obj in layer.objects:
        if obj.type == "MESH" and obj.data == mesh:
            return obj
    return None


def _write(mesh, built) -> None:
    write_result(mesh, built.adf, built.stats, built.pack, built.geometry_hash, built.settings, built.source_hash,
                 get_prefs())
    SESSION.landed(mesh.name, built)
    for window in getattr(bpy.context.window_manager, "windows", ()):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


def _take_finished() -> None:
    for name, job in SESSION.finished():
        mesh = bpy.data.meshes.get((name, None))
        if mesh is None or not _is_live(mesh) or job.cancel_requested:
            continue
        if job.exception is not None:
            traceback.print_exception(job.exception)
            SESSION.entry(name).last_error = f"live update failed: {job.exception!r}"
        elif job.error is not None:
            SESSION.entry(name).last_error = job.error
            print(f"ADF live: '{name}': {job.error}")
        elif job.result is not None:
            _write(mesh, job.result)


def _start_due(synchronous: bool) -> None:
    for name in SESSION.due():
        mesh = bpy.data.meshes.get((name, None))
        obj = None if mesh is None or not _is_live(mesh) else _object_of(mesh)
        if obj is None:
            SESSION.forget(name)
            continue
        prefs = get_prefs()
        settings = status.resolved_settings(mesh, prefs)
        vertices, triangles = evaluated_triangles(obj, bpy.context.evaluated_depsgraph_get())
        geometry = geometry_hash(vertices, triangles)
        status.remember(obj, geometry)
        digest = source_hash(geometry, settings)
        entry = SESSION.entry(name)
        try:
            header = store.read_header(mesh)
        except StorageError:
            header = None  # damaged data is replaced by the update
        if header is not None and header.get("source_hash") == digest:
            entry.changed_at = None  # up to date (an edit undone before it was built)
            continue
        remembered = SESSION.remembered(name, digest)
        if remembered is not None:  # undo or redo brought this geometry back: its ADF, at once
            entry.changed_at = None
            _write(mesh, remembered)
            continue
        if len(triangles) == 0:
            entry.changed_at, entry.last_error = None, "no faces to build an ADF of"
            continue
        job = LiveJob(name=name, vertices=vertices, triangles=triangles, settings=settings,
                      geometry_hash=geometry, source_hash=digest, pack_fn=gpu_pack_function(prefs, stored=False))
        SESSION.start(name, job, synchronous=synchronous)
        return  # one start per tick


def tick(synchronous: bool = False) -> float:
    """The timer: write finished updates, start a due one. Returns the next interval; never raises."""
    t0, c0 = time.perf_counter(), time.thread_time()
    try:
        _take_finished()
        _start_due(synchronous)
        if synchronous:
            _take_finished()
    except Exception:  # noqa: BLE001 - a timer that raises is removed by Blender: report and go on
        traceback.print_exc()
    TICK_SECONDS.append(time.perf_counter() - t0)
    TICK_CPU_SECONDS.append(time.thread_time() - c0)
    del TICK_SECONDS[:-256], TICK_CPU_SECONDS[:-256]
    return INTERVAL


def start() -> None:
    """Register the timer (from the add-on's register)."""
    if not bpy.app.timers.is_registered(tick):
        bpy.app.timers.register(tick, first_interval=INTERVAL, persistent=True)


def stop() -> None:
    """Unregister the timer and stop every worker (from the add-on's unregister)."""
    if bpy.app.timers.is_registered(tick):
        bpy.app.timers.unregister(tick)
    SESSION.stop_all()
