"""View3D › Sidebar › ADF: status, build settings, stats, display settings of the active object."""

import bpy

from . import status
from .overlay.cache import CACHE as OVERLAY_CACHE
from .prefs import DEFAULTS, get_prefs
from .settings import BuildSettings
from .store import pack_info

#: Rows of the last view plan the Build for View sub-panel lists (a big scene has thousands of placements).
MAX_PLAN_ROWS = 40
ICONS = {status.NONE: "INFO", status.OK: "CHECKMARK", status.STALE: "ERROR", status.CORRUPT: "CANCEL",
         status.BAKED: "MOD_BOOLEAN"}


def _active_mesh_object(context):
    obj = context.active_object
    return obj if obj is not None and obj.type == "MESH" else None


def _status(context, obj) -> status.Status:
    # A panel must never raise: it would print a traceback on every redraw.
    try:
        return status.object_status(obj, context.evaluated_depsgraph_get(), get_prefs(context))
    except Exception as exc:  # noqa: BLE001
        return status.Status(status.CORRUPT, f"Cannot check the ADF: {exc}")


def _length(context, value) -> str:
    if not isinstance(value, (int, float)):
        return "-"
    units = context.scene.unit_settings
    try:
        return bpy.utils.units.to_string(units.system, "LENGTH", value * units.scale_length, precision=4)
    except Exception:  # noqa: BLE001 - unit formatting is cosmetic
        return f"{value:.5g}"


def _bytes(n) -> str:
    if n is None:
        return "-"
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.2f} {unit}"
        n /= 1024


class _ADFPanel:
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "ADF"


class _MeshSubPanel(_ADFPanel):
    """A sub-panel of the ADF panel, shown only while the active object is a mesh."""

    bl_parent_id = "VIEW3D_PT_adf"

    @classmethod
    def poll(cls, context):
        return _active_mesh_object(context) is not None


class VIEW3D_PT_adf(_ADFPanel, bpy.types.Panel):
    bl_label = "ADF"

    def draw(self, context):
        layout = self.layout
        obj = _active_mesh_object(context)
        if obj is None:
            layout.label(text="The active object is not a mesh", icon="INFO")
            return
        st = _status(context, obj)
        row = layout.row()
        row.alert = st.state in (status.STALE, status.CORRUPT)
        row.label(text=st.message, icon=ICONS[st.state])
        mark = _view_mark(context, obj, st)
        if mark is not None:
            row = layout.row()
            row.alert = mark[0] == "ERROR"
            row.label(text=mark[1], icon=mark[0])
        row = layout.row(align=True)
        row.operator("object.adf_build", text="Build" if st.state == status.NONE else "Rebuild", icon="FILE_REFRESH")
        row.operator("object.adf_delete", text="", icon="TRASH")
        _draw_live(layout, obj.data)


def _draw_live(layout, mesh) -> None:
    """The Live toggle and what live mode is doing (never raises)."""
    from .live.session import SESSION

    row = layout.row()
    row.enabled = mesh.library is None
    row.prop(mesh.adf_build, "live", icon="REC" if mesh.adf_build.live else "RADIOBUT_OFF")
    if not mesh.adf_build.live:
        return
    entry = SESSION.entries.get(mesh.name)
    if entry is None:
        return
    if entry.last_error:
        row = layout.row()
        row.alert = True
        row.label(text=f"Live: {entry.last_error}", icon="ERROR")
    elif entry.job is not None:
        layout.label(text=f"Live: updating ({entry.job.phase})…", icon="TIME")
    elif entry.changed_at is not None:
        layout.label(text="Live: waiting for the edit to settle", icon="TIME")


def _view_mark(context, obj, st):
    """``(icon, text)``: is this view-built ADF coarser or finer than the current view needs? Never raises."""
    if st.state not in (status.OK, status.STALE) or not ((st.header or {}).get("stats") or {}).get("view"):
        return None
    try:
        return status.view_mark(obj, context, st.header)
    except Exception as exc:  # noqa: BLE001 - a panel must never raise
        return ("INFO", f"View check unavailable: {exc}")


class VIEW3D_PT_adf_build(_MeshSubPanel, bpy.types.Panel):
    bl_label = "Build Settings"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        mesh = _active_mesh_object(context).data
        settings = mesh.adf_build
        layout.prop(settings, "use_mesh_settings")
        prefs = get_prefs(context)
        owner = settings if settings.use_mesh_settings else prefs
        col = layout.column()
        col.enabled = settings.use_mesh_settings and mesh.library is None
        if owner is DEFAULTS:  # not enabled through the preferences: nothing to draw props of
            for name, value in vars(BuildSettings.from_rna(DEFAULTS)).items():
                col.label(text=f"{name}: {value}")
            return
        col.prop(owner, "kind")
        col.prop(owner, "max_level")
        col.prop(owner, "error_mode")
        sub = col.column()
        sub.active = owner.error_mode != "AUTO"
        sub.prop(owner, "error")
        sub = col.column()
        sub.active = owner.kind == "SURFACE"
        sub.prop(owner, "surface_tolerance")
        col.prop(owner, "max_memory_mb")
        col.prop(owner, "normals")
        col.prop(owner, "crack_free")
        col.prop(owner, "sheets")
        sub = col.column()
        sub.active = owner.sheets
        sub.prop(owner, "thickness")


class VIEW3D_PT_adf_stats(_MeshSubPanel, bpy.types.Panel):
    bl_label = "Statistics"

    def draw(self, context):
        layout = self.layout
        obj = _active_mesh_object(context)
        st = _status(context, obj)
        stats = (st.header or {}).get("stats") or {}
        if not stats:
            layout.label(text="No statistics (no valid ADF)")
            return
        try:
            VIEW3D_PT_adf_stats.draw_stats(layout, context, obj, stats)
        except Exception as exc:  # noqa: BLE001 - damaged stats in a valid header must not break the panel
            layout.label(text=f"Statistics unreadable: {exc}", icon="ERROR")

    @staticmethod
    def draw_stats(layout, context, obj, stats):
        col = layout.column(align=True)

        def line(label, value):
            row = col.row()
            row.label(text=label)
            row.label(text=str(value))

        line("Kind", str(stats.get("kind", "-")).title())
        line("Level", f"{stats.get('level_reached', '-')} of {stats.get('max_level', '-')}")
        line("Leaves", f"{stats.get('leaves', 0):,}")
        line("Cells (all levels)", f"{stats.get('cells', 0):,}")
        line("Samples", f"{stats.get('samples', 0):,}")
        line("Stored", _bytes(stats.get("bytes_total")))
        line("In memory", _bytes(stats.get("bytes_resident")))
        pack = pack_info(obj.data)
        if pack is not None:
            line("GPU pack", f"{len(pack.get('textures') or {})} textures")
        seconds = stats.get("build_seconds")
        line("Build time", f"{seconds:.2f} s" if isinstance(seconds, (int, float)) else "-")
        err = stats.get("max_error")
        line("Max error (measured)", _length(context, err) if isinstance(err, (int, float)) else "not measured")
        band = ((stats.get("error") or {}).get("band") or {}).get("max")
        if isinstance(band, (int, float)):
            line("Max error near surface", _length(context, band))
        view = stats.get("view")
        if isinstance(view, dict):
            # Build for View: what it was planned for and what that error is on screen.
            measured = view.get("measured_pixel_error")
            line("Built for view", f"{view.get('pixel_error', 0):g} px ({view.get('source', 'camera')})")
            line("On screen then", f"{measured:.2f} px measured" if isinstance(measured, (int, float))
                 else f"{view.get('predicted_pixel_error', 0):.2f} px predicted")
            if view.get("relaxed"):
                col.label(text=f"Relaxed by the scene GPU budget to ~{view.get('planned_pixel_error', 0):.2f} px",
                          icon="INFO")
        if stats.get("budget_limited"):
            col.label(text="Stopped by the memory budget", icon="ERROR")
        crack = stats.get("crack_free")
        if isinstance(crack, dict):
            line("Crack-free", f"{crack.get('t_junctions', 0):,} samples constrained")
        sheets = stats.get("sheets")
        if isinstance(sheets, dict) and sheets.get("faces"):
            # Where the mesh was treated as having sheets: the largest part's box, in local units.
            line("Sheets", f"{sheets.get('faces', 0):,} triangles, {sheets.get('parts', 0)} parts")
            line("Shell thickness", _length(context, sheets.get("thickness")))
            if sheets.get("sheet_leaves"):
                line("Sheet leaves", f"{sheets['sheet_leaves']:,}")
            if sheets.get("rim_leaves"):  # leaves that hold the outline where it is (core/rims.py)
                line("Rim leaves", f"{sheets['rim_leaves']:,}")
            for part in (sheets.get("largest_parts") or [])[:2]:
                lo, hi = part.get("bounds") or ([0, 0, 0], [0, 0, 0])
                col.label(text="  in " + " .. ".join("(" + ", ".join(f"{x:.3g}" for x in v) + ")" for v in (lo, hi)),
                          icon="MOD_SOLIDIFY")
        unmet = stats.get("threshold_unmet")
        if isinstance(unmet, dict) and unmet.get("leaves"):
            line("Threshold not promised", f"{unmet['leaves']:,} max-level leaves")
        plan = stats.get("plan")
        if isinstance(plan, dict) and plan.get("model") == "tradeoff_model":
            # The target field's choice, from the trade-off report's model, next to what was measured.
            line("Target error", _length(context, plan.get("target_error")))
            line("Model picked", f"level {plan.get('max_level')}, threshold {_length(context, plan.get('error'))}")
            line("Predicted error", _length(context, plan.get("predicted_error")))
            line("Predicted memory", _bytes(plan.get("predicted_bytes")))
            if plan.get("meets_target") is False:
                col.label(text="Target out of reach: raise Max Level or the budget", icon="ERROR")
            if plan.get("cheaper_kind"):
                col.label(text=f"A {str(plan['cheaper_kind']).title()} ADF would need less memory", icon="INFO")
        elif isinstance(plan, dict):
            line("Target error", _length(context, plan.get("target_error")))
            line("Threshold", _length(context, plan.get("error")))
        for warning in stats.get("warnings") or []:
            col.label(text=str(warning), icon="ERROR")


class VIEW3D_PT_adf_display(_MeshSubPanel, bpy.types.Panel):
    bl_label = "Display"
    bl_options = {"DEFAULT_CLOSED"}

    def draw_header(self, context):
        self.layout.prop(context.active_object.adf_display, "show", text="")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        display = context.active_object.adf_display
        layout.active = display.show
        layout.prop(display, "mode")
        layout.prop(display, "view")
        layout.prop(display, "normals")
        col = layout.column(align=True)
        col.prop(display, "iso")
        col.prop(display, "eps")
        col = layout.column(align=True)
        col.prop(display, "max_iterations")
        col.prop(display, "safety_factor")
        if display.show:
            # What the overlay made of it: GPU memory used, or why nothing is drawn (budget, damage).
            report = OVERLAY_CACHE.report(context.active_object.data)
            if report is not None:
                row = layout.row()
                row.alert = report[0] == "ERROR"
                row.label(text=report[1], icon=report[0])


class VIEW3D_PT_adf_view(_ADFPanel, bpy.types.Panel):
    """Build ADFs for View and the plan it made, per object."""

    bl_label = "Build for View"
    bl_parent_id = "VIEW3D_PT_adf"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        from .view_ops import last_plan

        layout = self.layout
        layout.operator("object.adf_build_for_view", icon="CAMERA_DATA")
        prefs = get_prefs(context)
        if prefs is not DEFAULTS:  # the budget the next run uses unless the operator is given one
            layout.prop(prefs, "scene_gpu_budget_mb")
        plan = last_plan(context.scene)
        if plan is None:
            layout.label(text="No plan yet", icon="INFO")
            return
        try:
            VIEW3D_PT_adf_view.draw_plan(layout, context, plan)
        except Exception as exc:  # noqa: BLE001 - damaged plan text must not break the panel
            layout.label(text=f"Plan unreadable: {exc}", icon="ERROR")

    @staticmethod
    def draw_plan(layout, context, plan):
        col = layout.column(align=True)
        budget = plan.get("gpu_budget_bytes")
        col.label(text=f"{plan.get('pixel_error', 0):g} px from the {plan.get('source', 'camera')}; GPU "
                       f"{_bytes(plan.get('predicted_gpu_bytes'))} predicted, "
                       f"{_bytes(plan.get('measured_gpu_bytes'))} stored"
                       + (f", budget {_bytes(budget)}" if budget else ""))
        if not plan.get("fits", True):
            col.label(text="Over the budget even at the coarsest level", icon="ERROR")
        rows = plan.get("rows") or []
        for row in rows[:MAX_PLAN_ROWS]:
            box = layout.box().column(align=True)
            if not row.get("built"):
                box.label(text=f"{row.get('name')}: skipped, {row.get('skipped')}", icon="HIDE_ON")
                continue
            short = row.get("relaxed") or row.get("meets_target") is False
            icon = "ERROR" if short else "CHECKMARK"
            if row.get("kept"):
                box.label(text=f"{row.get('name')}: kept, level {row.get('measured_level')} still fits this view",
                          icon="CHECKMARK")
            elif row.get("ceiling"):
                c = row["ceiling"]
                box.label(text=f"{row.get('name')}: levels {c.get('min_level')}-{c.get('max_level')} across it"
                               + (", refined for this view" if row.get("refined") else "") + ", threshold "
                               f"{_length(context, row.get('threshold'))}", icon=icon)
            else:
                box.label(text=f"{row.get('name')}: level {row.get('level')}, threshold "
                               f"{_length(context, row.get('threshold'))}", icon=icon)
            box.label(text=f"GPU {_bytes(row.get('predicted_gpu_bytes'))} predicted, "
                           f"{_bytes(row.get('measured_gpu_bytes'))} measured")
            measured = row.get("measured_pixel_error")
            box.label(text=f"Error {row.get('predicted_pixel_error', 0):.2f} px predicted, "
                           + (f"{measured:.2f} px measured" if isinstance(measured, (int, float)) else "not measured")
                           + (" (relaxed by the budget)" if row.get("relaxed") else
                              " (out of reach at Max Level)" if row.get("meets_target") is False else ""))
            if row.get("shared_with"):
                shared = row["shared_with"]
                box.label(text=f"Shares its ADF with {', '.join(shared[:3])}"
                               + (f" and {len(shared) - 3} more" if len(shared) > 3 else ""))
        if len(rows) > MAX_PLAN_ROWS:
            layout.label(text=f"… and {len(rows) - MAX_PLAN_ROWS} more objects (scene['adf_view_plan'] has all)")
class VIEW3D_PT_adf_export(_MeshSubPanel, bpy.types.Panel):
    """The field out again: a mesh at an iso level, or an OpenVDB level set (+ Volume object)."""

    bl_label = "Export"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        col = self.layout.column(align=True)
        col.operator("object.adf_to_mesh", icon="MESH_DATA")
        col.operator("object.adf_export_vdb", icon="VOLUME_DATA")
        stats = (_status(context, _active_mesh_object(context)).header or {}).get("stats") or {}
        cell = (stats.get("domain") or {}).get("finest_cell") if isinstance(stats, dict) else None
        if isinstance(cell, (int, float)):
            # What an iso of "two cells" is in object units, and the .vdb's voxel size.
            col.label(text=f"Finest cell (voxel): {_length(context, cell)}")
        col.label(text="Iso and Adaptivity: Adjust Last Operation (F9)", icon="INFO")
