"""Live mode's state, per mesh, and its worker jobs — no bpy.

Each live mesh has an :class:`Entry`: when it last changed (the handlers mark it), the job building it,
the last ADF built in this session (kept with its source, so the next edit is an incremental
:func:`adf_addon.core.rebuild.rebuild`), and a short history of recent results keyed by their source
hash, so undo, which brings an earlier geometry back, finds that geometry's ADF without building it.

The timer (:mod:`.handlers`) calls :meth:`LiveSession.due` for meshes whose last change is older than
the debounce, starts at most one :class:`LiveJob` per tick, and takes finished ones with
:meth:`LiveSession.finished`. Everything that touches bpy stays on the main thread; a job sees plain
arrays only.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field

from ...core import Mesh
from ...core.build import check_tree_budget
from ...core.errors import ADFError
from ...core.rebuild import rebuild
from ...core.stats import summary
from ...planning import planned_build
from ..settings import BuildSettings
from ..thread_job import ThreadJob

#: Seconds without a new change before a live mesh is rebuilt (a sculpt stroke is many depsgraph updates).
DEBOUNCE = 0.3
#: Results remembered per mesh for undo and redo: at most this many, and beyond the newest two only while
#: they fit in HISTORY_BYTES (a level-8 bunny with its source and pack holds about 42 MB).
HISTORY = 8
HISTORY_BYTES = 256 * 2**20


class LiveCancelled(Exception):
    """Raised inside a live job when it is stopped (a newer edit, the add-on disabled, a file loaded)."""


@dataclass
class Built:
    """A finished live build: what the store and the overlay need."""

    adf: object
    stats: dict
    pack: object | None
    geometry_hash: str
    source_hash: str
    settings: dict
    seconds: float
    bytes: int | None = None  # memory held, once estimated (:func:`_bytes`)


@dataclass(kw_only=True)
class LiveJob(ThreadJob):
    """One live update of one mesh: an incremental rebuild from ``previous`` when its settings still hold,
    otherwise a full build (kept with its source, so the next edit is incremental)."""

    cancelled_error = LiveCancelled
    thread_name = "adf-live"

    name: str
    vertices: object
    triangles: object
    settings: BuildSettings
    geometry_hash: str
    source_hash: str
    previous: object | None = None
    pack_fn: Callable | None = None
    result: Built | None = None
    error: str | None = None

    def run(self, progress=None):
        t0 = time.perf_counter()
        if self._thread is not None:
            _lower_priority()
        try:
            mesh = Mesh.from_arrays(self.vertices, self.triangles)
            params = self.settings.params()
            check_tree_budget(len(mesh.faces), params)
            if self.previous is not None and self.previous.source is not None:
                adf = rebuild(self.previous, mesh, progress=self._progress)
            else:
                adf = planned_build(mesh, params, progress=self._progress, keep_source=True)
            pack = self.pack_fn(adf, normals=self.settings.normals) if self.pack_fn is not None else None
            self.result = Built(adf, summary(adf), pack, self.geometry_hash, self.source_hash,
                                self.settings.canonical(), time.perf_counter() - t0)
        except ADFError as exc:
            self.error = str(exc)

    def _drop_result(self) -> None:
        self.result = None


def _lower_priority() -> None:
    """Let the UI thread win the CPU over this worker (Linux: a thread's own nice value; elsewhere nothing)."""
    import os
    import threading

    try:
        os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)
    except (AttributeError, OSError):
        pass


@dataclass
class Entry:
    """One live mesh's state."""

    changed_at: float | None = None
    job: LiveJob | None = None
    previous: object | None = None
    previous_settings: dict | None = None
    history: OrderedDict = field(default_factory=OrderedDict)
    last_error: str | None = None
    updates: int = 0


def _bytes(built: Built) -> int:
    """Memory a remembered result holds: the ADF as queried, its source and its GPU pack (estimated once)."""
    if built.bytes is None:
        from ...core.stats import resident_bytes

        source = built.adf.source
        held = resident_bytes(built.adf) + (sum(a.nbytes for a in source.arrays().values()) if source else 0)
        textures = getattr(built.pack, "textures", None) or {}
        built.bytes = held + sum(getattr(t, "nbytes", 0) for t in textures.values())
    return built.bytes


class LiveSession:
    """Every live mesh's :class:`Entry`, by mesh name."""

    def __init__(self, debounce: float = DEBOUNCE):
        self.debounce = debounce
        self.entries: dict[str, Entry] = {}

    def entry(self, name: str) -> Entry:
        return self.entries.setdefault(name, Entry())

    def mark(self, name: str, now: float | None = None) -> None:
        """The mesh changed (or may have): rebuild it once it has been quiet for the debounce."""
        self.entry(name).changed_at = time.monotonic() if now is None else now

    def due(self, now: float | None = None) -> list[str]:
        """Meshes quiet for the debounce and not being built, oldest change first."""
        now = time.monotonic() if now is None else now
        ready = [(e.changed_at, n) for n, e in self.entries.items()
                 if e.changed_at is not None and e.job is None and now - e.changed_at >= self.debounce]
        return [n for _, n in sorted(ready)]

    def busy(self) -> bool:
        return any(e.job is not None or e.changed_at is not None for e in self.entries.values())

    def start(self, name: str, job: LiveJob, synchronous: bool = False) -> None:
        """Run ``job`` for ``name`` in a worker thread (or at once), seeding it with the last ADF when its
        settings still hold."""
        entry = self.entry(name)
        entry.changed_at = None
        if entry.previous is not None and entry.previous_settings == job.settings.canonical():
            job.previous = entry.previous
        entry.job = job
        if synchronous:
            job.run()
        else:
            job.start()

    def finished(self) -> list[tuple[str, LiveJob]]:
        """``(name, job)`` of the jobs that ended since the last call (their entries freed)."""
        out = []
        for name, entry in self.entries.items():
            job = entry.job
            if job is not None and job.done:
                entry.job = None
                out.append((name, job))
        return out

    def landed(self, name: str, built: Built) -> None:
        """A result was written: the next edit rebuilds from it; undo can find it by its source hash."""
        entry = self.entry(name)
        entry.previous, entry.previous_settings = built.adf, built.settings
        entry.history[built.source_hash] = built
        entry.history.move_to_end(built.source_hash)
        while len(entry.history) > HISTORY or (
                len(entry.history) > 2 and sum(_bytes(b) for b in entry.history.values()) > HISTORY_BYTES):
            entry.history.popitem(last=False)
        entry.updates += 1
        entry.last_error = None

    def remembered(self, name: str, source_hash: str) -> Built | None:
        entry = self.entries.get(name)
        return None if entry is None else entry.history.get(source_hash)

    def forget(self, name: str) -> None:
        """Stop a mesh's job and drop its state (live turned off, the mesh removed)."""
        entry = self.entries.pop(name, None)
        if entry is not None and entry.job is not None:
            entry.job.cancel()

    def stop_all(self, wait: float = 5.0) -> None:
        """Cancel every job and wait for the workers (up to ``wait`` seconds each); forget everything."""
        jobs = [e.job for e in self.entries.values() if e.job is not None]
        for job in jobs:
            job.cancel()
        for job in jobs:
            thread = job._thread
            if thread is not None:
                thread.join(wait)
        self.entries.clear()


#: The one session of this Blender process.
SESSION = LiveSession()
