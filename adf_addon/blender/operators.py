"""Build ADF and Delete ADF operators.

Build, per selected mesh object: read the evaluated triangles on the main
thread, skip meshes whose stored ADF has the same source hash ("up to
date"), build the rest — synchronously in :meth:`execute` (scripts,
background mode, redo) or in a worker thread polled by a timer in
:meth:`modal` (interactive; Esc cancels) — and write the results to the mesh
data-blocks on the main thread at the very end, as one undo step. A failure
or a cancel writes nothing for the objects concerned, so a previous ADF stays
intact.

Settings: a property given explicitly to the operator wins; the others come
from the mesh's own settings (``Mesh.adf_build``, written by every build) or,
for a mesh never built, from the add-on preferences.
"""

import time
import traceback
from dataclasses import dataclass, field

import bpy
from bpy.props import BoolProperty

from ..core.errors import ADFError, StorageError
from . import status, store
from .geometry import evaluated_triangles
from .job import BuildJob, BuildTask
from .modal import ModalJobMixin
from .prefs import get_prefs, gpu_layout
from .settings import BuildSettings, geometry_hash, source_hash
from .settings_props import BuildSettingsProps, skip_save


def gpu_pack_function(prefs, stored: bool = True):
    """The GPU packer in the preferences' layout, or None (not available, or ``stored`` and the preferences
    store no pack). ``stored=False``: the packer of a progressive build's landed levels, which must draw."""
    if stored and not prefs.store_gpu_pack:
        return None
    try:
        from ..gpu.pack import pack
    except ImportError:
        return None
    layout = gpu_layout(prefs)

    def pack_in_layout(adf, normals=False):
        return pack(adf, normals=normals, layout=layout)
    return pack_in_layout


#: Called on the main thread with ``(context, landed)`` for each level a *synchronous* progressive build lands
#: (scripts, background mode), where nothing draws by itself; the modal build shows each level in the viewport.
landed_hooks: list = []


def show_landed(context, landed) -> bool:
    """Draw a progressive build's landed level for its mesh until the build ends; whether it is shown."""
    from .overlay.cache import CACHE

    mesh = bpy.data.meshes.get((landed.name, None))
    if mesh is None or landed.pack is None:
        return False
    prefs = get_prefs()
    label = f"level {landed.level} of {landed.max_level}, building"
    entry = CACHE.show_preview(mesh, landed.adf, landed.pack, float(prefs.gpu_memory_mb) * 2**20, label)
    screen = getattr(context, "screen", None)
    for area in getattr(screen, "areas", ()):
        if area.type == "VIEW_3D":
            area.tag_redraw()
    return entry is not None


def write_result(mesh, adf, stats: dict, pack, geometry_hash: str, settings: dict, source_hash: str, prefs) -> None:
    """Store a built ADF in ``mesh`` (main thread), with its pack when the preferences store packs: the one
    place Build ADF, Build for View and live mode write what they built."""
    store.write_adf(mesh, adf, geometry_hash=geometry_hash, settings=settings, source_hash=source_hash, stats=stats,
                    keep_samples=bool(getattr(prefs, "store_gpu_samples", False)),
                    pack=pack if prefs.store_gpu_pack else None)


def _safe_pack(pack_fn):
    """Wrap the packer so that its failure costs the stored pack, not the ADF.

    The pack is a cache: without it the preview packs at draw time. An
    ADFError (e.g. the texture limits) is expected and only printed; anything
    else is a bug and gets a traceback.
    """
    def run(adf, normals=False):
        try:
            return pack_fn(adf, normals=normals)
        except ADFError as exc:
            print(f"ADF: GPU pack not stored: {exc}")
        except Exception:  # noqa: BLE001
            traceback.print_exc()
        return None
    return run


def _in_object_mode(cls, context, action: str) -> bool:
    """Operator poll: ADFs are written in Object Mode only (edit-mode undo would not restore the
    mesh's custom properties); elsewhere the button greys out with a reason."""
    if context.mode != "OBJECT":
        cls.poll_message_set(f"Switch to Object Mode to {action}")
        return False
    return True


def _plural(n: int, word: str) -> str:
    return f"{n:,} {word}{'' if n == 1 else 's'}"


def _mib(n: int) -> str:
    return f"{n / 2**20:.2f} MiB" if n >= 2**20 else f"{n / 1024:.1f} KiB"


def sync_progress(context, interval: float = 2.0):
    """``progress(phase, fraction)`` for a synchronous build (scripts, background mode, redo).

    With a window it drives the window manager's progress cursor. In
    background mode (no UI at all) it prints ``ADF build: <mesh>: <phase> NN%``
    when the phase changes, at every 10% and at least every ``interval``
    seconds, so a long scripted build is not silent. Returns ``(progress, end)``.
    """
    wm = context.window_manager if getattr(context, "window", None) is not None else None
    background = bpy.app.background
    last = {"phase": None, "step": -1, "t": time.monotonic()}
    if wm is not None:
        wm.progress_begin(0.0, 1.0)

    def progress(phase, fraction):
        if wm is not None:
            wm.progress_update(fraction)
        if not background:
            return
        step, now = int(fraction * 10), time.monotonic()
        if phase != last["phase"] or step != last["step"] or now - last["t"] >= interval:
            print(f"ADF build: {phase} {fraction:.0%}", flush=True)
            last.update(phase=phase, step=step, t=now)

    def end():
        if wm is not None:
            wm.progress_end()

    return progress, end


@dataclass
class Prepared:
    tasks: list = field(default_factory=list)
    up_to_date: list = field(default_factory=list)
    #: One-line messages of objects that cannot be built.
    errors: list = field(default_factory=list)


class BuildOperatorMixin(ModalJobMixin):
    """What every building operator shares: tasks from evaluated meshes, the synchronous and modal
    (Esc cancels) builds and the one-undo-step write of the results.

    A subclass (an operator) provides ``_prepare(context) -> Prepared | None``.
    Build ADF and Build ADFs for View (``view_ops.py``) use it.
    """

    def _task(self, obj, depsgraph, prefs, overrides, pack_fn, ceiling=None, previous=None) -> BuildTask | None:
        mesh = obj.data
        if mesh.library is not None or mesh.override_library is not None:
            raise StorageError(f"mesh '{mesh.name}' is linked from a library; make it local to build its ADF")
        if store.holds_bake(mesh):  # no build overwrites a stack's bake; damaged data is none
            raise StorageError(f"'{obj.name}' holds an ADF baked from its operation stack, not built from its mesh: "
                               "Build ADF does not replace it (Delete ADF first to build from the mesh)")
        owner = mesh.adf_build if mesh.adf_build.use_mesh_settings else prefs
        settings = BuildSettings.from_rna(owner, overrides)
        settings.params()  # ParameterError now, before any work
        vertices, triangles = evaluated_triangles(obj, depsgraph)
        if len(triangles) == 0:
            raise StorageError(f"'{obj.name}' has no faces to build an ADF of")
        geometry = geometry_hash(vertices, triangles)
        status.remember(obj, geometry)
        digest = source_hash(geometry, settings, ceiling)
        if self._up_to_date(mesh, digest):
            return None
        progressive = self._progressive()
        if progressive and pack_fn is None:
            pack_fn = gpu_pack_function(prefs, stored=False)  # the levels must draw; the result's pack is not stored
        return BuildTask(
            name=mesh.name, vertices=vertices, triangles=triangles, settings=settings,
            geometry_hash=geometry, source_hash=digest, error_points=int(prefs.error_points),
            pack_fn=_safe_pack(pack_fn) if pack_fn is not None else None, progressive=progressive,
            ceiling=ceiling, previous=previous,
        )

    def _progressive(self) -> bool:
        """Build coarse to fine? Interactively by default (the *Progressive* option); from a script only when
        the call sets ``progressive=True`` (so scripted builds do exactly what they did)."""
        if not hasattr(self, "progressive"):
            return False
        if not getattr(self, "_interactive", False) and not self.properties.is_property_set("progressive"):
            return False
        return bool(self.progressive)

    def _add_task(self, prepared: Prepared, name: str, obj, depsgraph, prefs, overrides, pack_fn,
                  ceiling=None, previous=None) -> None:
        """:meth:`_task` of ``obj`` into ``prepared``: a task, ``name`` as up to date, or ``name: error``."""
        try:
            task = self._task(obj, depsgraph, prefs, overrides, pack_fn, ceiling, previous)
        except ADFError as exc:
            prepared.errors.append(f"{name}: {exc}")
            return
        if task is None:
            prepared.up_to_date.append(name)
        else:
            prepared.tasks.append(task)

    @staticmethod
    def _up_to_date(mesh, digest: str) -> bool:
        """Whether the stored ADF was built from exactly this source and is intact.

        The full validation (not just the header) runs only when the hash
        matches, so damaged arrays under an intact header still get rebuilt;
        so does a damaged GPU pack (its error message says "rebuild the ADF").
        """
        try:
            header = store.read_header(mesh)
            if header is None or header.get("source_hash") != digest:
                return False
            store.load_adf(mesh, copy=False)  # validated, then dropped at once
            store.load_pack(mesh, samples=False)  # size checks only; the views are dropped at once
        except StorageError:
            return False  # damaged data is simply replaced by the build
        return True

    # ---------------------------------------------------------------- finish
    def _finish(self, context, prepared: Prepared, results: list) -> set:
        """Write successful results (main thread), report, and say whether anything changed."""
        from .overlay.cache import CACHE

        CACHE.end_previews()  # the stored ADFs (new, or the previous ones) are drawn again
        built = []
        prefs = get_prefs()
        errors = list(prepared.errors) + [f"{r.task.name}: {r.error}" for r in results if r.error]
        for r in results:
            if r.error:
                continue
            mesh = bpy.data.meshes.get((r.task.name, None))
            if mesh is None:
                self.report({"WARNING"}, f"mesh '{r.task.name}' disappeared during the build; result discarded")
                continue
            # (A progressive build packs to draw its levels: the preferences decide whether that pack is stored.)
            write_result(mesh, r.adf, r.stats, r.pack, r.task.geometry_hash, r.task.settings.canonical(),
                         r.task.source_hash, prefs)
            mesh.adf_build.apply(r.task.settings)
            built.append(r)
        for r in built:
            s = r.stats
            if r.copied_from is not None:
                self.report({"INFO"}, f"ADF of '{r.task.name}': the same geometry and settings as "
                                      f"'{r.copied_from}', built once")
                continue
            self.report({"INFO"}, f"Built ADF of '{r.task.name}': {_plural(s['leaves'], 'cell')}, "
                                  f"{_plural(s['samples'], 'sample')}, {_mib(s['bytes_total'])}, {r.seconds:.2f} s")
            landed = (r.adf.info.get("progressive") or {})
            if landed and landed.get("landed") != r.task.settings.max_level:
                self.report({"INFO"}, f"ADF of '{r.task.name}': kept level {landed['landed']} of "
                                      f"{r.task.settings.max_level} (refining was stopped)")
            if s.get("budget_limited"):
                self.report({"WARNING"}, f"ADF of '{r.task.name}' stopped at level {s.get('level_reached')} of "
                                         f"{s.get('max_level')}: the {r.task.settings.max_memory_mb:g} MiB memory "
                                         "budget cannot hold more; raise it for a finer ADF")
        for name in prepared.up_to_date:
            self.report({"INFO"}, f"ADF of '{name}' is up to date")
        # Failures are errors only when nothing else succeeded: in background
        # mode an ERROR report makes bpy.ops raise, which a partial success
        # should not do.
        ok = bool(built or prepared.up_to_date)
        for message in errors:
            self.report({"WARNING" if ok else "ERROR"}, message)
        return {"FINISHED"} if ok else {"CANCELLED"}

    # ------------------------------------------------------------ execution
    def execute(self, context):
        prepared = self._prepare(context)
        if prepared is None:
            return {"CANCELLED"}
        progress, end = sync_progress(context)
        job = BuildJob(prepared.tasks)
        if landed_hooks:
            job.on_level = lambda landed: [hook(context, landed) for hook in list(landed_hooks)]
        try:
            results = job.run(progress=progress)
        except BaseException:
            from .overlay.cache import CACHE

            CACHE.end_previews()
            raise
        finally:
            end()
        return self._finish(context, prepared, results)

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        self._interactive = True
        prepared = self._prepare(context)
        if prepared is None:
            return {"CANCELLED"}
        return self._start_build(context, prepared)

    def _start_build(self, context, prepared) -> set:
        """Build ``prepared`` in the worker, polled by :meth:`modal`, or finish at once when nothing is to build."""
        if not prepared.tasks:
            self._end_modal(context)
            return self._finish(context, prepared, [])
        self._prepared = prepared
        self._job = BuildJob(prepared.tasks)
        self._job.start()
        self._begin_modal(context)
        self._status(context, "Building ADF… (Esc to cancel)")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        job = self._job
        if event.type == "TIMER":
            for landed in job.take_landed():  # main thread: upload the level and redraw
                self._shown = show_landed(context, landed) or getattr(self, "_shown", False)
        if event.type in {"RET", "NUMPAD_ENTER"} and event.value == "PRESS" and getattr(self, "_shown", False):
            job.stop_refining()
            self._status(context, "Keeping the levels built so far…")
        return self._poll_job(context, event, job, "Cancelling ADF build…", self._running_text,
                              lambda job: self._built(context, job))

    def _running_text(self, job) -> str:
        if getattr(self, "_shown", False) and not job.stop_requested:
            return f"ADF {job.phase}: {job.fraction:.0%} (Enter keeps the level drawn, Esc cancels)"
        return f"ADF {job.phase}: {job.fraction:.0%} (Esc to cancel)"

    def _built(self, context, job) -> set:
        """The build worker ended (last timer event): report a bug or a cancel, or write the results."""
        self._end_modal(context)
        if job.exception is not None or job.cancel_requested or job.cancelled:
            from .overlay.cache import CACHE

            CACHE.end_previews()  # nothing written: the previous ADF is drawn again
        if job.exception is not None:
            traceback.print_exception(job.exception)
            self.report({"ERROR"}, f"ADF build failed: {job.exception!r} (details in the console)")
            return {"CANCELLED"}
        if job.cancel_requested or job.cancelled:
            self.report({"INFO"}, "ADF build cancelled; nothing changed")
            return {"CANCELLED"}
        return self._finish(context, self._prepared, job.results)

    def cancel(self, context):
        """Blender aborts the modal operator (file load, window closed): stop the worker, change nothing."""
        from .overlay.cache import CACHE

        self._stop_job(getattr(self, "_job", None))
        CACHE.end_previews()
        self._end_modal(context)


class OBJECT_OT_adf_build(BuildOperatorMixin, bpy.types.Operator):
    """Build adaptively sampled distance fields of the selected mesh objects (Esc cancels)"""

    bl_idname = "object.adf_build"
    bl_label = "Build ADF"
    bl_options = {"REGISTER", "UNDO"}
    __annotations__ = {
        **skip_save(BuildSettingsProps.__annotations__),
        "progressive": BoolProperty(
            name="Progressive", default=True, options={"SKIP_SAVE"},
            description="Draw a coarse ADF at once and refine it level by level (4, 6, ... up to Max Level); "
                        "Enter keeps the level drawn, Esc cancels. From a script only when set explicitly"),
    }

    @classmethod
    def poll(cls, context):
        return _in_object_mode(cls, context, "build ADFs")

    # ---------------------------------------------------------- preparation
    def _overrides(self) -> dict:
        return {n: getattr(self, n) for n in BuildSettings.field_names() if self.properties.is_property_set(n)}

    def _prepare(self, context) -> Prepared | None:
        """Tasks for the selected meshes; None (after an error report) when there is nothing to build."""
        objects = list(context.selected_objects)
        if not objects:
            self.report({"ERROR"}, "Select one or more mesh objects to build ADFs of")
            return None
        others = [o.name for o in objects if o.type != "MESH"]
        meshes = [o for o in objects if o.type == "MESH"]
        if not meshes:
            self.report({"ERROR"}, f"Build ADF needs mesh objects; not a mesh: {', '.join(others)}")
            return None
        if others:
            self.report({"WARNING"}, f"Skipped objects that are not meshes: {', '.join(others)}")
        prefs = get_prefs(context)
        overrides = self._overrides()
        depsgraph = context.evaluated_depsgraph_get()
        pack_fn = gpu_pack_function(prefs)
        prepared, seen = Prepared(), {}
        for obj in meshes:
            mesh = obj.data
            if mesh.as_pointer() in seen:
                self.report({"WARNING"}, f"'{obj.name}' shares its mesh with '{seen[mesh.as_pointer()]}': built once")
                continue
            seen[mesh.as_pointer()] = obj.name
            self._add_task(prepared, obj.name, obj, depsgraph, prefs, overrides, pack_fn)
        if not prepared.tasks and not prepared.up_to_date:
            for message in prepared.errors:
                self.report({"ERROR"}, message)
            return None
        if len(prepared.tasks) == 1 and not overrides:
            # Show what is actually used in the redo panel (and make redo repeat it).
            prepared.tasks[0].settings.to_rna(self)
        return prepared


class OBJECT_OT_adf_delete(bpy.types.Operator):
    """Delete the ADFs stored on the meshes of the selected objects"""

    bl_idname = "object.adf_delete"
    bl_label = "Delete ADF"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _in_object_mode(cls, context, "delete ADFs")

    def execute(self, context):
        deleted, seen = [], set()
        for obj in context.selected_objects:
            mesh = obj.data if obj.type == "MESH" else None
            if mesh is None or mesh.as_pointer() in seen:
                continue
            seen.add(mesh.as_pointer())
            if mesh.library is not None:
                self.report({"WARNING"}, f"mesh '{mesh.name}' is linked from a library; its ADF cannot be deleted")
                continue
            if store.delete(mesh):
                deleted.append(mesh.name)
        if not deleted:
            self.report({"INFO"}, "No ADF to delete on the selected objects")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Deleted the ADF of {', '.join(repr(n) for n in deleted)}")
        return {"FINISHED"}


def draw_object_menu(self, context):
    """Object menu entries (appended to VIEW3D_MT_object)."""
    layout = self.layout
    layout.separator()
    layout.operator(OBJECT_OT_adf_build.bl_idname, icon="MOD_REMESH")
    layout.operator("object.adf_build_for_view", icon="CAMERA_DATA")
    layout.operator(OBJECT_OT_adf_delete.bl_idname)
