"""View3D › Sidebar › ADF › Operation Stack: the active object's steps, their options, what is left out, Apply."""

import bpy

from ..panel import _MeshSubPanel
from . import overlay

#: The options each operation shows (the rest are kept but not used).
OPTIONS = {"UNION": ("operand", "blend"), "DIFFERENCE": ("operand", "blend"), "INTERSECTION": ("operand", "blend"),
           "OFFSET": ("distance",), "SHELL": ("thickness", "side"), "MORPH": ("operand", "t")}
ICONS = {"UNION": "SELECT_EXTEND", "DIFFERENCE": "SELECT_SUBTRACT", "INTERSECTION": "SELECT_INTERSECT",
         "OFFSET": "FULLSCREEN_ENTER", "SHELL": "MOD_SOLIDIFY", "MORPH": "MOD_SIMPLEDEFORM"}


class ADF_UL_stack_steps(bpy.types.UIList):
    """One row per step: its operation, its operand (or a warning for a missing one), and its toggle."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=item.bl_rna.properties["operation"].enum_items[item.operation].name,
                  icon=ICONS.get(item.operation, "DOT"))
        if "operand" in OPTIONS[item.operation]:
            if item.operand is None:
                row.label(text="no operand", icon="ERROR")
            else:
                row.label(text=item.operand.name, icon="OBJECT_DATA")
        row.prop(item, "enabled", text="", emboss=False, icon="HIDE_OFF" if item.enabled else "HIDE_ON")


class VIEW3D_PT_adf_stack(_MeshSubPanel, bpy.types.Panel):
    bl_label = "Operation Stack"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        stack = obj.adf_stack
        row = layout.row()
        row.template_list("ADF_UL_stack_steps", "", stack, "steps", stack, "active", rows=3)
        column = row.column(align=True)
        column.operator_menu_enum("object.adf_stack_add", "operation", text="", icon="ADD")
        column.operator("object.adf_stack_remove", text="", icon="REMOVE")
        column.separator()
        column.operator("object.adf_stack_move", text="", icon="TRIA_UP").direction = "UP"
        column.operator("object.adf_stack_move", text="", icon="TRIA_DOWN").direction = "DOWN"
        if 0 <= stack.active < len(stack.steps):
            step = stack.steps[stack.active]
            box = layout.box()
            box.prop(step, "operation")
            for name in OPTIONS[step.operation]:
                box.prop(step, name)
        for message in overlay.problems(obj):
            row = layout.row()
            row.alert = True
            row.label(text=message, icon="ERROR")
        if len(stack.steps):
            layout.operator("object.adf_stack_apply", icon="CHECKMARK")
