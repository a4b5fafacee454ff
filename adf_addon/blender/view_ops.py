"""Build ADFs for View: every mesh the scene camera (or the viewport) sees, at the level its screen size needs.

The planning is the core's (:mod:`adf_addon.planning.view`); this module only
reads Blender's scene into its inputs and hands its settings to the Build ADF
machinery: :class:`OBJECT_OT_adf_build_for_view` shares
:class:`.operators.BuildOperatorMixin` with Build ADF and only prepares
differently (it plans instead of reading the panel's settings), so the
evaluated-mesh reading, the up-to-date skip, the synchronous and modal (Esc
cancels) builds, the storing as one undo step and the "nothing written on
failure" rule are the same code. Interactively the planning (probes: seconds
per new mesh) runs in a thread first (:class:`.job.CallJob`).

* Placements: ``depsgraph.object_instances`` — every visible mesh object and
  every mesh object a visible collection instance (or another instancer)
  places, at Blender's own instance matrix. Placements of one mesh
  data-block share its ADF, built for the most demanding one.
* The camera: the scene camera with the render resolution (percentage and
  pixel aspect included, through ``calc_matrix_camera``), or with *From
  Viewport* the 3D view's own view and region size. Orthographic cameras are
  planned with their constant pixels per unit; panoramic ones are refused.
* The plan is written to ``scene["adf_view_plan"]`` (JSON: the rows of
  :meth:`ViewPlan.rows` plus measured GPU MiB and pixel errors) for the
  panel, and each built ADF's stats get a ``view`` entry that the status
  compares with the current view (``status.view_mark``).
* View-built ADFs that still fit the new view are kept (:func:`still_fits`),
  so a slightly moved camera does not rebuild the scene.
* *Vary Across Objects* (on by default): each ADF also gets a level ceiling that varies across it
  (:mod:`adf_addon.planning.view_ceiling`): fine near the camera, coarse far away and out of view.
  Such an ADF is built keeping its source, held here in memory (:data:`_SOURCES`), so the next
  Build for View from another camera *refines* it (:func:`adf_addon.core.rebuild.refine`: only the
  regions whose level changed are evaluated again, no sample is queried twice) when the mesh, the max
  level and the threshold are the same; otherwise it is built again.
"""

from __future__ import annotations

import json
import math
import traceback
from dataclasses import dataclass, field

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

from ..core.errors import ADFError, ParameterError
from ..core.mesh import Mesh
from ..planning import view as view_plan
from . import store
from .cameras import as_matrix, camera_key, scene_camera, viewport_camera
from .geometry import evaluated_triangles
from .job import CallJob
from .operators import BuildOperatorMixin, Prepared, _in_object_mode, gpu_pack_function
from .prefs import get_prefs

#: Scene custom property holding the last plan (JSON).
PLAN_KEY = "adf_view_plan"
#: Probes of the trade-off model by mesh content hash, so a re-plan after a camera move is quick.
_PROBES: dict = {}
_MAX_PROBES = 64
VIEW_KIND_ITEMS = [
    ("BOUNDARY", "Boundary", "Refine only cells the surface crosses (the trade-off report's cheaper kind)"),
    ("SURFACE", "Surface", "Error bounded near the surface, relative to the distance elsewhere"),
]
DEFAULT_VIEW_MAX_LEVEL = 10
#: View-varying ADFs with their sources by mesh name: ``(source hash, ADF)``, the newest few (each
#: holds its mesh and float64 samples: about 2.5x the stored ADF).
_SOURCES: dict = {}
_MAX_SOURCES = 8


@dataclass
class ScenePlacements:
    """Mesh placements read from the depsgraph: planner inputs plus what the build needs."""

    objects: list = field(default_factory=list)  # view_plan.SceneObject
    owner: dict = field(default_factory=dict)  # key (mesh name) -> original object to build from
    errors: list = field(default_factory=list)


def scene_placements(context, depsgraph) -> ScenePlacements:
    """Every visible mesh placement (instances included), meshes read once per data-block."""
    out = ScenePlacements()
    meshes: dict = {}
    view_layer = context.view_layer
    for inst in depsgraph.object_instances:
        ob = inst.object
        if ob.type != "MESH":
            continue
        original = ob.original
        if inst.is_instance:
            parent = inst.parent.original if inst.parent is not None else None
            if parent is not None and not parent.visible_get(view_layer=view_layer):
                continue
            name = f"{original.name} (instanced by {parent.name if parent else '?'})"
        else:
            if not original.visible_get(view_layer=view_layer):
                continue
            name = original.name
        data = original.data
        key = data.name_full  # equal to the name for local meshes (the only ones built)
        if key not in meshes:
            try:
                vertices, triangles = evaluated_triangles(original, depsgraph)
                meshes[key] = Mesh.from_arrays(vertices.astype(np.float64), triangles) if len(triangles) else None
                out.owner[key] = original
            except (ADFError, RuntimeError) as exc:
                meshes[key] = None
                out.errors.append(f"{name}: {exc}")
                continue
        if meshes[key] is None:
            if key not in out.owner:
                continue
            out.errors.append(f"{name}: no faces to build an ADF of")
            continue
        out.objects.append(view_plan.SceneObject(name, meshes[key], as_matrix(inst.matrix_world), key=key))
    return out


@dataclass
class PlanInputs:
    """What the planner needs, read from Blender on the main thread (plain data afterwards)."""

    scene: ScenePlacements
    camera: view_plan.ViewCamera
    pixel_error: float
    kind: str
    max_level: int
    gpu_budget_mb: float | None
    max_memory_mb: float
    source: str
    keep_fitting: bool = True
    vary: bool = True


@dataclass
class ViewPrepared(Prepared):
    plan: view_plan.ViewPlan | None = None
    source: str = "camera"
    #: Keys whose stored view-built ADF still fits this view (also in ``up_to_date``).
    kept: list = field(default_factory=list)
    #: Keys refined from the previous view's ADF rather than built (filled from the results).
    refined: list = field(default_factory=list)
    camera: view_plan.ViewCamera | None = None


def still_fits(obj, depsgraph, planned: view_plan.PlannedADF) -> float | None:
    """The on-screen error of ``obj``'s stored view-built ADF for this plan, when it may stay; else None.

    It stays when it was built for a view from this very geometry and kind, its
    measured near-surface error seen from the new view is within what the plan
    allows (the pixel error, or the relaxed one), it is no deeper than planned
    (the scene budget counts on that), and the view does not ask for half its
    accuracy or less (``status.FINER_FACTOR``: then memory could be saved). A view-varying plan is never
    "kept": its ceiling says exactly what the view needs, and a different one is refined (cheap).
    """
    from .status import FINER_FACTOR, cached_geometry_hash

    if planned.ceiling is not None:
        return None
    mesh = obj.data
    try:
        header = store.read_header(mesh)
        if header is None or header.get("geometry_hash") != cached_geometry_hash(obj, depsgraph):
            return None
        store.load_adf(mesh, copy=False)  # validated, then dropped at once
    except ADFError:
        return None
    stats = header.get("stats") or {}
    built = stats.get("view")
    band = _band_max(stats)
    if not isinstance(built, dict) or band is None or (header.get("settings") or {}).get("kind") != planned.params.kind:
        return None
    if not isinstance(stats.get("max_level"), int) or stats["max_level"] > planned.level:
        return None
    if planned.px_per_local <= FINER_FACTOR * float(built.get("px_per_local") or 0.0):
        return None
    now = planned.pixel_error_of(band)
    return now if now <= max(planned.pixel_error, planned.predicted_pixel_error) else None


def _mib(n) -> str:
    return "-" if n is None else f"{n / 2**20:.2f} MiB"


class OBJECT_OT_adf_build_for_view(BuildOperatorMixin, bpy.types.Operator):
    """Build the ADF every visible mesh needs for this view: near-surface error below Pixel Error on screen,
    within the scene GPU budget (Esc cancels)"""

    bl_idname = "object.adf_build_for_view"
    bl_label = "Build ADFs for View"
    bl_options = {"REGISTER", "UNDO"}
    __annotations__ = {
        "pixel_error": FloatProperty(
            name="Pixel Error", default=1.0, soft_min=0.1, soft_max=10.0, options={"SKIP_SAVE"},
            description="Largest near-surface error allowed on screen, in pixels, from each object's nearest "
                        "visible point"),
        "gpu_budget_mb": FloatProperty(
            name="GPU Budget (MiB)", default=0.0, min=0.0, soft_max=65536.0, options={"SKIP_SAVE"},
            description="Predicted GPU memory all planned ADFs may take (0: no limit; unset: the preferences' "
                        "Scene GPU Budget). Objects with the least screen area are coarsened first"),
        "max_level": IntProperty(
            name="Max Level", default=DEFAULT_VIEW_MAX_LEVEL, min=0, max=12, options={"SKIP_SAVE"},
            description="Deepest level any ADF gets, however close its object is"),
        "kind": EnumProperty(name="Kind", items=VIEW_KIND_ITEMS, default="BOUNDARY", options={"SKIP_SAVE"},
                             description="Which cells are refined (the trade-off model's kinds)"),
        "keep_fitting": BoolProperty(
            name="Keep Fitting ADFs", default=True, options={"SKIP_SAVE"},
            description="Keep view-built ADFs that already meet this view (measured error within Pixel Error, "
                        "no deeper than planned, not twice as fine as needed) instead of rebuilding them for a "
                        "slightly different camera"),
        "vary": BoolProperty(
            name="Vary Across Objects", default=True, options={"SKIP_SAVE"},
            description="Refine each object where the camera sees it closely and keep it coarse far away and out "
                        "of view (a level ceiling that varies across the object); a new view then refines it"),
        "use_viewport": BoolProperty(
            name="From Viewport", default=False, options={"SKIP_SAVE"},
            description="Plan for the 3D viewport's view and size instead of the scene camera and render size"),
    }

    @classmethod
    def poll(cls, context):
        return _in_object_mode(cls, context, "build ADFs")

    def _budget(self, prefs) -> float | None:
        value = self.gpu_budget_mb if self.properties.is_property_set("gpu_budget_mb") else getattr(
            prefs, "scene_gpu_budget_mb", 0.0)
        return float(value) if value > 0 else None

    # ------------------------------------------------------------ planning
    def _inputs(self, context) -> PlanInputs | None:
        """Everything the planner needs, read on the main thread; None (after an error report) when unusable."""
        prefs = get_prefs(context)
        depsgraph = context.evaluated_depsgraph_get()
        pixel_error = float(self.pixel_error)
        if not (math.isfinite(pixel_error) and pixel_error > 0):
            self.report({"ERROR"}, f"Pixel Error must be positive, got {pixel_error:g}; nothing was built")
            return None
        try:
            camera = viewport_camera(context) if self.use_viewport else scene_camera(context.scene, depsgraph)
        except ParameterError as exc:
            self.report({"ERROR"}, f"Build for View: {exc}; nothing was built")
            return None
        return PlanInputs(
            scene=scene_placements(context, depsgraph), camera=camera, pixel_error=pixel_error,
            kind=self.kind.lower(), max_level=int(self.max_level), gpu_budget_mb=self._budget(prefs),
            max_memory_mb=float(prefs.max_memory_mb), source="viewport" if self.use_viewport else "camera",
            keep_fitting=bool(self.keep_fitting), vary=bool(self.vary))

    @staticmethod
    def _plan(inputs: PlanInputs, progress=None) -> view_plan.ViewPlan:
        """The core's plan (no bpy: this runs in the planning thread of an interactive run)."""
        if len(_PROBES) > _MAX_PROBES:
            _PROBES.clear()
        return view_plan.plan_view(
            inputs.scene.objects, inputs.camera, inputs.pixel_error, kind=inputs.kind, max_level=inputs.max_level,
            gpu_budget_mb=inputs.gpu_budget_mb, max_memory_mb=inputs.max_memory_mb, probes=_PROBES,
            progress=progress, vary=inputs.vary)

    def _tasks_for(self, context, inputs: PlanInputs, plan: view_plan.ViewPlan) -> ViewPrepared | None:
        """Build tasks of the planned ADFs (main thread: reads the evaluated meshes); None when none."""
        prefs = get_prefs(context)
        depsgraph = context.evaluated_depsgraph_get()
        prepared = ViewPrepared(errors=list(inputs.scene.errors), plan=plan, source=inputs.source,
                                camera=inputs.camera)
        pack_fn = gpu_pack_function(prefs)
        for key, adf in plan.adfs.items():
            owner = inputs.scene.owner[key]
            kept = still_fits(owner, depsgraph, adf) if inputs.keep_fitting else None
            if kept is not None:
                # Built for a slightly different view and still good for this one: no churn of rebuilds.
                self.report({"INFO"}, f"ADF of '{key}' still fits this view (~{kept:.2f} px): kept")
                prepared.up_to_date.append(key)
                prepared.kept.append(key)
                continue
            previous = _previous_view(owner, depsgraph, adf)
            # The stored ADF's threshold serves this view too (within a step below the wanted one): keep it,
            # so the ADF is refined rather than rebuilt.
            threshold = float(previous.params["error"]) if previous is not None else adf.threshold
            overrides = {"kind": adf.params.kind, "error_mode": "error", "error": threshold,
                         "max_level": adf.level}
            self._add_task(prepared, key, owner, depsgraph, prefs, overrides, pack_fn, adf.ceiling, previous)
            task = prepared.tasks[-1] if prepared.tasks and prepared.tasks[-1].name == key else None
            if task is not None and adf.ceiling is not None:
                task.view = (inputs.camera, adf.placements)
        for p in plan.skipped:
            self.report({"INFO"}, f"Skipped '{p.name}': {p.reason} (its ADF, if any, is left as it is)")
        for adf in plan.adfs.values():
            if not adf.relaxed and not adf.info.get("meets_target", True):
                self.report({"WARNING"}, f"'{adf.key}' needs more than Max Level {inputs.max_level} (or the "
                                         f"memory budget) for {adf.pixel_error:g} px: planned "
                                         f"~{adf.predicted_pixel_error:.2f} px")
        if not plan.fits:
            self.report({"WARNING"}, f"The planned ADFs ({_mib(plan.predicted_gpu_bytes)}) do not fit the "
                                     f"{_mib(plan.gpu_budget_bytes)} GPU budget even at level "
                                     f"{view_plan.MIN_LEVEL}")
        if not prepared.tasks and not prepared.up_to_date:
            self._write_plan(context, prepared, [])
            for message in prepared.errors:
                self.report({"ERROR"}, message)
            if not prepared.errors:
                self.report({"WARNING"}, "No visible mesh in view: nothing to build")
            return None
        return prepared

    def _prepare(self, context) -> ViewPrepared | None:
        """Synchronous runs (scripts, background mode, redo): plan and prepare in this thread."""
        inputs = self._inputs(context)
        if inputs is None:
            return None
        try:
            plan = self._plan(inputs)
        except ADFError as exc:
            self.report({"ERROR"}, f"Build for View: {exc}; nothing was built")
            return None
        return self._tasks_for(context, inputs, plan)

    # ------------------------------------------------- interactive: plan in a thread, then build
    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        inputs = self._inputs(context)
        if inputs is None:
            return {"CANCELLED"}
        self._inputs_taken = inputs
        self._planner = CallJob(lambda progress: self._plan(inputs, progress))
        self._planner.start()
        self._begin_modal(context)
        self._status(context, "Planning ADFs for the view… (Esc to cancel)")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        planner = getattr(self, "_planner", None)
        if planner is None:
            return BuildOperatorMixin.modal(self, context, event)  # building: Build ADF's own loop

        def planned(planner):
            self._planner = None
            return self._planned(context, planner)

        return self._poll_job(context, event, planner, "Cancelling Build for View (after the current probe)…",
                              lambda job: f"Planning ADFs for the view: {job.phase} (Esc to cancel)", planned)

    def _planned(self, context, planner: CallJob) -> set:
        """The planning thread finished: report its failure, or build what it planned."""
        if planner.cancelled or planner.cancel_requested:
            self._end_modal(context)
            self.report({"INFO"}, "Build for View cancelled; nothing changed")
            return {"CANCELLED"}
        if planner.exception is not None:
            self._end_modal(context)
            if isinstance(planner.exception, ADFError):
                self.report({"ERROR"}, f"Build for View: {planner.exception}; nothing was built")
            else:
                traceback.print_exception(planner.exception)
                self.report({"ERROR"}, f"Build for View failed: {planner.exception!r} (details in the console)")
            return {"CANCELLED"}
        prepared = self._tasks_for(context, self._inputs_taken, planner.result)
        if prepared is None:
            self._end_modal(context)
            return {"CANCELLED"}
        return self._start_build(context, prepared)

    def cancel(self, context):
        self._stop_job(getattr(self, "_planner", None))
        BuildOperatorMixin.cancel(self, context)

    def _finish(self, context, prepared: ViewPrepared, results: list) -> set:
        plan = prepared.plan
        for r in results:
            if r.error or r.stats is None:
                continue
            adf = plan.adfs.get(r.task.name)
            if adf is not None:
                projected = (getattr(r.adf, "info", None) or {}).get("projected_error") or {}
                r.stats["view"] = _view_stats(adf, prepared.source, _band_max(r.stats), prepared.camera,
                                              projected.get("max"))
            if r.task.ceiling is not None and getattr(r.adf, "source", None) is not None:
                _SOURCES.pop(r.task.name, None)
                _SOURCES[r.task.name] = (r.task.source_hash, r.adf)
                while len(_SOURCES) > _MAX_SOURCES:
                    _SOURCES.pop(next(iter(_SOURCES)))
        # What the job did, not what it was offered: a changed setting makes a refinement a build.
        prepared.refined = [r.task.name for r in results if r.adf is not None and r.task.ceiling is not None
                            and ((r.adf.info or {}).get("rebuild") or {}).get("incremental")]
        if prepared.refined:
            self.report({"INFO"}, f"Refined for this view (not rebuilt): {', '.join(prepared.refined)}")
        outcome = BuildOperatorMixin._finish(self, context, prepared, results)
        self._write_plan(context, prepared, results)
        for adf in plan.relaxed:
            self.report({"INFO"}, f"Budget: '{adf.key}' relaxed to {adf.predicted_pixel_error:.2f} px "
                                  f"(level {adf.level})")
        return outcome

    def _write_plan(self, context, prepared: ViewPrepared, results) -> None:
        plan = prepared.plan
        measured = {}
        for key in plan.adfs:
            mesh = bpy.data.meshes.get((key, None))
            measured[key] = _measured(mesh) if mesh is not None else {}
        rows = plan.rows()
        for row in rows:
            if row["built"]:
                row["kept"] = row["key"] in prepared.kept
                row["refined"] = row["key"] in prepared.refined
            m = measured.get(row["key"]) if row["built"] else None
            if m:
                row["measured_gpu_bytes"] = m.get("gpu_bytes")
                band = m.get("band_max")
                row["measured_pixel_error"] = None if band is None else band * plan.adfs[row["key"]].px_per_local
                if row.get("ceiling") and isinstance(m.get("view_pixel_error"), (int, float)):
                    row["measured_pixel_error"] = m["view_pixel_error"]  # point by point (see _view_stats)
                row["measured_level"] = m.get("level")
        doc = {**plan.summary(), "rows": rows, "source": prepared.source,
               "measured_gpu_bytes": sum(m.get("gpu_bytes") or 0 for m in measured.values())}
        context.scene[PLAN_KEY] = json.dumps(doc, default=float)


def _band_max(stats) -> float | None:
    band = ((stats or {}).get("error") or {}).get("band") or {}
    value = band.get("max")
    return float(value) if isinstance(value, (int, float)) else None


def _previous_view(obj, depsgraph, planned: view_plan.PlannedADF):
    """The ADF (with its source) of ``obj``'s mesh that the last view built and is still stored, when the new
    plan can refine it: same geometry, kind and max level, and a threshold that serves the new view."""
    from .status import cached_geometry_hash

    entry = _SOURCES.get(obj.data.name)
    if planned.ceiling is None or entry is None:
        return None
    digest, adf = entry
    try:
        header = store.read_header(obj.data)
    except ADFError:
        return None
    if header is None or header.get("source_hash") != digest or \
            header.get("geometry_hash") != cached_geometry_hash(obj, depsgraph):
        return None
    if adf.max_level != planned.level or adf.kind != planned.params.kind or adf.source is None or \
            not planned.accepts_threshold(float(adf.params.get("error") or 0.0)):
        return None
    return adf


def _view_stats(adf: view_plan.PlannedADF, source: str, band_max: float | None, camera=None,
                projected: float | None = None) -> dict:
    """What the status later compares with the current view (JSON-able). ``projected``: a varying ADF's error
    measured point by point from the camera (its band maximum is in the regions meant to be coarse)."""
    measured = projected if projected is not None else None if band_max is None else band_max * adf.px_per_local
    return {
        "varying": adf.ceiling_facts,
        "camera": camera_key(camera),
        "source": source,
        "pixel_error": adf.pixel_error,
        "planned_pixel_error": max(adf.pixel_error, adf.predicted_pixel_error),
        "px_per_local": adf.px_per_local,
        "target_error": adf.target_error,
        "level": adf.level,
        "threshold": adf.threshold,
        "relaxed": adf.relaxed,
        "predicted_gpu_bytes": adf.predicted_gpu_bytes,
        "predicted_pixel_error": adf.predicted_pixel_error,
        "measured_pixel_error": measured,
    }


def _measured(mesh) -> dict:
    """Stored level, band max error and GPU pack bytes of ``mesh``'s ADF (empty when none is readable)."""
    try:
        header = store.read_header(mesh)
    except ADFError:
        return {}
    if header is None:
        return {}
    stats = header.get("stats") or {}
    return {"level": stats.get("level_reached"), "band_max": _band_max(stats), "gpu_bytes": stored_gpu_bytes(mesh),
            "view_pixel_error": (stats.get("view") or {}).get("measured_pixel_error")}


def stored_gpu_bytes(mesh) -> int | None:
    """Bytes of the GPU textures stored with ``mesh``'s ADF (what the overlay uploads), or None.

    Counted from the stored textures' own shapes and dtypes, so the figure
    follows whatever the packer (``adf_addon.gpu.pack``) lays out.
    """
    info = store.pack_info(mesh)
    textures = (info or {}).get("textures")
    if not isinstance(textures, dict):
        return None
    try:
        return int(sum(math.prod(m["shape"]) * np.dtype(m["dtype"]).itemsize for m in textures.values()))
    except (KeyError, TypeError, ValueError):
        return None


def last_plan(scene) -> dict | None:
    """The plan the last Build for View wrote to ``scene``, or None; never raises."""
    try:
        doc = json.loads(scene[PLAN_KEY])
    except Exception:  # noqa: BLE001 - informative only (panel)
        return None
    return doc if isinstance(doc, dict) else None
