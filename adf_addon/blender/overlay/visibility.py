"""The *Alone* display mode: the mesh's own drawing is reduced to its bounds while the ADF shows.

Blender cannot hide a mesh's surface from a viewport while keeping the
object visible (hiding the object would also hide its selection, outline and
children, and take it out of ``context.visible_objects``). So Alone sets the
object's *Display As* to ``BOUNDS`` — the object stays selectable and
visible as a box — and restores the previous value when the mode changes or
*Show ADF* is turned off. The previous value is kept in the object's
``adf_display`` (saved with the file), so it survives saving, reloading and
undo. Renders are unaffected: *Display As* only concerns the viewport.
"""

from __future__ import annotations

#: The display type the mesh gets while its ADF is shown alone.
HIDDEN_DISPLAY = "BOUNDS"


def wants_hidden(obj) -> bool:
    display = obj.adf_display
    return bool(display.show and display.mode == "ALONE")


def sync(obj) -> None:
    """Make ``obj``'s viewport display match its ADF display mode (called by the property updates)."""
    display = obj.adf_display
    if wants_hidden(obj) and not display.mesh_hidden:
        display.saved_display_type = obj.display_type
        obj.display_type = HIDDEN_DISPLAY
        display.mesh_hidden = True
    elif not wants_hidden(obj) and display.mesh_hidden:
        if obj.display_type == HIDDEN_DISPLAY:  # unless the user chose another one meanwhile
            obj.display_type = display.saved_display_type or "TEXTURED"
        display.mesh_hidden = False
