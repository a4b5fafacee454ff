"""View3D › Sidebar › ADF: status, build settings, stats, display settings of the active object."""

import bpy

from . import status
from .overlay.cache import CACHE as OVERLAY_CACHE
from .prefs import DEFAULTS, get_prefs
from .settings import BuildSettings
from .store import pack_info

ICONS = {status.NONE: "INFO", status.OK: "CHECKMARK", status.STALE: "ERROR", status.CORRUPT: "CANCEL"}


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
        row = layout.row(align=True)
        row.operator("object.adf_build", text="Build" if st.state == status.NONE else "Rebuild", icon="FILE_REFRESH")
        row.operator("object.adf_delete", text="", icon="TRASH")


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
