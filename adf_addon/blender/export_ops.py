"""ADF to Mesh and Export ADF as OpenVDB… — the field out again, as Blender data.

*ADF to Mesh* meshes the stored ADF of each selected object at an iso level
(:func:`adf_addon.export.adf_to_mesh`) into a new mesh object next to the
source: same collections, same transform (the ADF is in object space). One
undo step; Iso and Adaptivity are in the redo panel.

*Export ADF as OpenVDB…* writes the active object's ADF as a level set
(:func:`adf_addon.export.adf_to_vdb`) through a file browser, then adds a
Volume object on that file at the source's transform, so Volume to Mesh, Grid
to Mesh or Sample Grid can use it at once. Nothing here uses grid nodes, so it
works the same on Blender 4.5 (where they are experimental) and 5.x.

Long work runs in a worker thread polled by a timer (progress in the status
bar and cursor, Esc cancels) when invoked from the UI; scripts and background
mode run it synchronously. Every failure (no ADF, a damaged one, an empty
iso level, an unwritable path, no OpenVDB) is reported and creates nothing.
"""

import os
import traceback

import bpy
import numpy as np
from bpy_extras.io_utils import ExportHelper

from ..core.errors import ADFError
from ..export.mesh_check import check_mesh
from ..export.mesh_file import check_output_path
from ..export.to_mesh import DEFAULT_ADAPTIVITY, adf_to_mesh, check_options
from ..export.to_vdb import DEFAULT_HALF_WIDTH, GRID_NAME, adf_to_vdb
from . import status, store
from .export_job import ExportJob
from .modal import ModalJobMixin
from .prefs import get_prefs


def _interactive(context) -> bool:
    return not bpy.app.background and getattr(context, "window", None) is not None


def _poll(cls, context, action: str) -> bool:
    if context.mode != "OBJECT":
        cls.poll_message_set(f"Switch to Object Mode to {action}")
        return False
    obj = context.active_object
    if obj is None or obj.type != "MESH":
        cls.poll_message_set(f"Select a mesh object with an ADF to {action}")
        return False
    return True


def source_adf(obj):
    """The stored ADF of ``obj``'s mesh; :class:`ADFError` when it has none or it is damaged."""
    if obj is None or obj.type != "MESH":
        raise ADFError(f"'{getattr(obj, 'name', None)}' is not a mesh object")
    adf = store.load_adf(obj.data)  # StorageError (an ADFError) when damaged
    if adf is None:
        raise ADFError(f"'{obj.name}' has no ADF: build one first (Build ADF)")
    return adf


def warn_if_stale(op, context, obj) -> None:
    """Report a WARNING when ``obj``'s ADF no longer matches its mesh or settings (it is used anyway)."""
    try:
        st = status.object_status(obj, context.evaluated_depsgraph_get(), get_prefs(context))
    except Exception:  # noqa: BLE001 - a status check must not stop an export
        return
    if st.state == status.STALE:
        op.report({"WARNING"}, f"'{obj.name}': {st.message}; using the stored ADF (rebuild for the current mesh)")


def link_beside(new_obj, source) -> None:
    """Put ``new_obj`` in ``source``'s collections at ``source``'s world transform."""
    collections = list(source.users_collection) or [bpy.context.scene.collection]
    for collection in collections:
        collection.objects.link(new_obj)
    new_obj.matrix_world = source.matrix_world.copy()


def mesh_from_arrays(name: str, vertices: np.ndarray, faces: np.ndarray):
    """A new mesh data-block of (V, 3) vertices and (F, 3) triangles, written with ``foreach_set``."""
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.loops.add(faces.size)
    mesh.polygons.add(len(faces))
    mesh.vertices.foreach_set("co", np.ascontiguousarray(vertices, dtype=np.float32).ravel())
    mesh.loops.foreach_set("vertex_index", np.ascontiguousarray(faces, dtype=np.int32).ravel())
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    return mesh


def _select_only(context, objects) -> None:
    for obj in context.view_layer.objects:
        obj.select_set(False)
    for obj in objects:
        obj.select_set(True)
    if objects:
        context.view_layer.objects.active = objects[0]


class _ExportModal(ModalJobMixin):
    """Runs ``self._work`` as an :class:`ExportJob`: synchronously, or modally with Esc."""

    _verb = "Export"

    def _run(self, context, work):
        job = ExportJob(work)
        if not getattr(self, "_from_ui", False) or not _interactive(context):
            wm = context.window_manager if _interactive(context) else None
            if wm is not None:
                wm.progress_begin(0.0, 1.0)
            try:
                job.run(progress=(lambda _p, f: wm.progress_update(f)) if wm is not None else None)
            finally:
                if wm is not None:
                    wm.progress_end()
            return self._end(context, job)
        self._job = job
        job.start()
        self._begin_modal(context)
        self._status(context, f"{self._verb}… (Esc to cancel)")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        return self._poll_job(context, event, self._job, f"Cancelling {self._verb}…",
                              lambda job: f"{self._verb}: {job.phase} {job.fraction:.0%} (Esc to cancel)",
                              lambda job: self._ended(context, job))

    def _ended(self, context, job) -> set:
        self._end_modal(context)
        return self._end(context, job)

    def cancel(self, context):
        self._stop_job(getattr(self, "_job", None))
        self._end_modal(context)

    def _end(self, context, job):
        if job.exception is not None:
            traceback.print_exception(job.exception)
            self.report({"ERROR"}, f"{self._verb} failed: {job.exception!r} (details in the console)")
            return {"CANCELLED"}
        if job.cancelled:
            self.report({"INFO"}, f"{self._verb} cancelled; nothing created")
            return {"CANCELLED"}
        if job.error is not None:
            self.report({"ERROR"}, job.error)
            return {"CANCELLED"}
        return self._finish(context, job.result)


class OBJECT_OT_adf_to_mesh(_ExportModal, bpy.types.Operator):
    """Mesh the ADF of each selected object at an iso level: a new watertight mesh object next to it (Esc cancels)"""

    bl_idname = "object.adf_to_mesh"
    bl_label = "ADF to Mesh"
    bl_options = {"REGISTER", "UNDO"}
    _verb = "ADF to Mesh"

    iso: bpy.props.FloatProperty(
        name="Iso", subtype="DISTANCE", default=0.0, soft_min=-1.0, soft_max=1.0, precision=5,
        description="Level to mesh, in object units: above 0 an outer shell, below 0 an inner one",
    )
    adaptivity: bpy.props.FloatProperty(
        name="Adaptivity", subtype="FACTOR", default=DEFAULT_ADAPTIVITY, min=0.0, max=1.0,
        description="Merge flat regions into fewer, larger triangles (0: one quad per crossed voxel face)",
    )

    @classmethod
    def poll(cls, context):
        return _poll(cls, context, "mesh its ADF")

    def _sources(self, context):
        """``[(object name, ADF)]`` of the selected meshes with an ADF, the active one first; errors."""
        active = context.active_object
        objects = [active] + [o for o in context.selected_objects if o is not active and o.type == "MESH"]
        sources, errors = [], []
        for obj in objects:
            try:
                adf = source_adf(obj)
                check_options(adf, self.iso, self.adaptivity)
            except ADFError as exc:
                errors.append(f"{obj.name}: {exc}")
                continue
            warn_if_stale(self, context, obj)
            sources.append((obj.name, adf))
        return sources, errors

    def invoke(self, context, event):
        self._from_ui = True
        return self.execute(context)

    def execute(self, context):
        sources, errors = self._sources(context)
        if not sources:
            for message in errors:
                self.report({"ERROR"}, message)
            return {"CANCELLED"}
        self._errors = errors
        return self._run(context, self.make_work(sources, self.iso, self.adaptivity))

    @staticmethod
    def make_work(sources, iso: float, adaptivity: float):
        """``work(progress)`` meshing every ``(name, ADF)``: ``[(name, vertices, faces, checks | message)]``."""
        n = len(sources)

        def work(progress):
            out = []
            for i, (name, adf) in enumerate(sources):
                def report(phase, f, i=i, name=name):
                    progress(f"{name}: {phase}", (i + 0.9 * f) / n)
                try:
                    vertices, faces = adf_to_mesh(adf, iso=iso, adaptivity=adaptivity, progress=report)
                except ADFError as exc:
                    out.append((name, None, None, str(exc)))
                    continue
                progress(f"{name}: checking", (i + 0.9) / n)
                out.append((name, vertices, faces, check_mesh(vertices, faces)))
            return out

        return work

    def _finish(self, context, results):
        created = []
        for name, vertices, faces, checks in results:
            source = bpy.data.objects.get(name)
            if vertices is None or source is None:
                self._errors.append(f"{name}: {checks if vertices is None else 'the object disappeared'}")
                continue
            label = f"{name} ADF mesh"
            obj = bpy.data.objects.new(label, mesh_from_arrays(label, vertices, faces))
            link_beside(obj, source)
            created.append(obj)
            closed = "watertight" if checks["watertight"] and checks["manifold"] else "NOT watertight"
            self.report({"INFO"}, f"ADF to Mesh: '{obj.name}': {len(faces):,} triangles, {closed}")
        for message in self._errors:
            self.report({"WARNING" if created else "ERROR"}, message)
        if not created:
            return {"CANCELLED"}
        _select_only(context, created)
        return {"FINISHED"}


class OBJECT_OT_adf_export_vdb(_ExportModal, bpy.types.Operator, ExportHelper):
    """Write the active object's ADF as an OpenVDB level set (.vdb) and add a Volume object on it (Esc cancels)"""

    bl_idname = "object.adf_export_vdb"
    bl_label = "Export ADF as OpenVDB…"
    bl_options = {"REGISTER", "UNDO"}
    _verb = "OpenVDB export"

    filename_ext = ".vdb"
    filter_glob: bpy.props.StringProperty(default="*.vdb", options={"HIDDEN"})
    half_width: bpy.props.FloatProperty(
        name="Half Width", default=DEFAULT_HALF_WIDTH, min=1.0, max=64.0,
        description="Narrow-band half-width in voxels (the background is this times the voxel size)",
    )
    add_volume: bpy.props.BoolProperty(
        name="Add Volume Object", default=True,
        description="Add a Volume object on the written file at the source object's transform",
    )

    @classmethod
    def poll(cls, context):
        return _poll(cls, context, "export its ADF")

    def invoke(self, context, event):
        obj = context.active_object
        try:
            source_adf(obj)  # say so now, not after the file browser
        except ADFError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        if not self.filepath:
            folder = os.path.dirname(bpy.data.filepath) if bpy.data.filepath else os.getcwd()
            self.filepath = os.path.join(folder, bpy.path.clean_name(obj.name) + self.filename_ext)
        self._from_ui = True
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        source = context.active_object
        try:
            adf = source_adf(source)
            path = check_output_path(bpy.path.abspath(self.filepath), (".vdb",))
        except ADFError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        warn_if_stale(self, context, source)
        self._source_name = source.name
        return self._run(context, self.make_work(adf, path, self.half_width))

    @staticmethod
    def make_work(adf, path: str, half_width: float):
        """``work(progress)`` writing ``adf`` to ``path``: returns :func:`adf_to_vdb`'s info."""
        return lambda progress: adf_to_vdb(adf, path, half_width=half_width, progress=progress)

    def _finish(self, context, info):
        self.report({"INFO"}, f"Wrote {info['path']}: {info['active_voxels']:,} active voxels, "
                              f"{info['bytes'] / 2**20:.2f} MiB, voxel {info['voxel_size']:.4g}")
        source = bpy.data.objects.get(self._source_name)
        if not self.add_volume or source is None:
            return {"FINISHED"}
        try:
            obj = add_volume_object(source, info["path"], info["voxel_size"])
        except ADFError as exc:
            self.report({"WARNING"}, f"The file was written but Blender cannot load it as a Volume: {exc}")
            return {"FINISHED"}
        _select_only(context, [obj])
        return {"FINISHED"}


#: Blender before 5.0 reads a grid's voxel values as cell centres: its Volume to Mesh (and display)
#: put voxel ``ijk`` at index ``ijk + 0.5``, i.e. half a voxel along +x, +y, +z from where the file's
#: transform (and OpenVDB, Houdini, Blender 5.0) put it. Measured with the exported file: the
#: Volume to Mesh vertices of 4.5.17 are OpenVDB's own mesh of the file moved by (0.5, 0.5, 0.5)
#: voxels, to 1e-6 voxel; 5.0.1's coincide with it.
HALF_VOXEL_SHIFT = bpy.app.version < (5, 0, 0)


def volume_matrix(source, voxel_size: float):
    """World matrix of the Volume object: the source's, moved back half a voxel (in the source's own axes)
    on Blender versions that read voxels as cell centres, so the Volume's level 0 is the ADF's zero level."""
    from mathutils import Matrix

    if not HALF_VOXEL_SHIFT:
        return source.matrix_world.copy()
    return source.matrix_world @ Matrix.Translation((-0.5 * voxel_size,) * 3)


def add_volume_object(source, path: str, voxel_size: float):
    """A Volume object on ``path`` at ``source``'s transform (see :func:`volume_matrix`); removes the
    data-block again if its grids cannot load."""
    label = f"{source.name} ADF volume"
    volume = bpy.data.volumes.new(label)
    relative = bpy.data.filepath and bpy.context.preferences.filepaths.use_relative_paths
    volume.filepath = bpy.path.relpath(path) if relative else path  # as Blender's own file pickers do
    if not volume.grids.load() or GRID_NAME not in volume.grids:
        message = volume.grids.error_message or f"no grid named '{GRID_NAME}'"
        bpy.data.volumes.remove(volume)
        raise ADFError(message)
    obj = bpy.data.objects.new(label, volume)
    link_beside(obj, source)
    obj.matrix_world = volume_matrix(source, voxel_size)
    return obj


def draw_object_menu(self, context):
    """Object menu entries (appended to VIEW3D_MT_object after the build entries)."""
    layout = self.layout
    layout.operator(OBJECT_OT_adf_to_mesh.bl_idname, icon="MESH_DATA")
    layout.operator(OBJECT_OT_adf_export_vdb.bl_idname, icon="VOLUME_DATA")


def draw_export_menu(self, context):
    """File › Export entry."""
    self.layout.operator(OBJECT_OT_adf_export_vdb.bl_idname, text="ADF as OpenVDB (.vdb)")
