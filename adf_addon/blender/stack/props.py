"""The stack's stored steps: ``Object.adf_stack`` (``ADFStack``), a list of ``ADFStackStep`` like modifiers.

Numbers are plain float properties, so they animate (keyframes, drivers) and each frame's draw reads them
afresh; the operand is an object pointer, so renaming it keeps the step, and deleting it leaves an empty
pointer that the panel names and the draw leaves out (:mod:`.resolve`). Nothing is clamped beyond what the
field operations check: a thickness of 0 or a t of 1.5 is kept as typed and reported as the error it is.
"""

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

OPERATIONS = (
    ("UNION", "Union", "The object and the operand together (min)"),
    ("DIFFERENCE", "Difference", "The object with the operand cut away (max(f, -g))"),
    ("INTERSECTION", "Intersection", "Where the object and the operand overlap (max)"),
    ("OFFSET", "Offset", "Grow (positive) or shrink (negative) the surface"),
    ("SHELL", "Shell", "Hollow to a wall of the given thickness"),
    ("MORPH", "Morph", "Blend towards the operand: (1 - t) f + t g"),
)
SIDES = (("INWARD", "Inward", "The solid's outer skin"), ("OUTWARD", "Outward", "A skin around the solid"),
         ("CENTRED", "Centred", "Centred on the surface"))


def _redraw(_self, context):
    for window in getattr(context.window_manager, "windows", ()):
        for area in window.screen.areas:
            if area.type == "VIEW_3D":
                area.tag_redraw()


def _mesh_objects(_self, obj) -> bool:
    return obj.type == "MESH"


class ADFStackStep(bpy.types.PropertyGroup):
    operation: EnumProperty(name="Operation", items=OPERATIONS, default="UNION", update=_redraw)
    operand: PointerProperty(name="Operand", type=bpy.types.Object, poll=_mesh_objects, update=_redraw,
                             description="The mesh object whose ADF this step combines with the object's")
    enabled: BoolProperty(name="Enabled", default=True, update=_redraw, description="Apply this step")
    blend: FloatProperty(name="Blend", default=0.0, subtype="DISTANCE", update=_redraw,
                         description="Blend radius of a union, difference or intersection (0: sharp)")
    distance: FloatProperty(name="Distance", default=0.05, subtype="DISTANCE", update=_redraw,
                            description="Offset distance: positive grows, negative shrinks")
    thickness: FloatProperty(name="Thickness", default=0.05, subtype="DISTANCE", update=_redraw,
                             description="Shell wall thickness")
    side: EnumProperty(name="Side", items=SIDES, default="INWARD", update=_redraw)
    t: FloatProperty(name="t", default=0.5, soft_min=0.0, soft_max=1.0, update=_redraw,
                     description="Morph parameter: 0 the object, 1 the operand")


class ADFStack(bpy.types.PropertyGroup):
    steps: CollectionProperty(type=ADFStackStep)
    active: IntProperty(name="Active Step", default=0)
