"""Property definitions: build settings (shared), per-mesh build settings, per-object display settings.

:class:`.settings_props.BuildSettingsProps` is a mixin whose annotations the
Build operator, the per-mesh :class:`ADFBuildSettings` and the add-on
preferences all get, so the three can never disagree on names, ranges or
defaults (the defaults are :class:`.settings.BuildSettings`'s). It lives in
its own module because the preferences need it and this module needs the
preferences (per-mesh settings start from them).

:class:`ADFDisplaySettings` (``Object.adf_display``) holds what the GPU
preview overlay reads; it lives on the object so instances sharing one mesh
(and one ADF) can be shown differently.
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from .prefs import get_prefs
from .settings import BuildSettings
from .settings_props import BuildSettingsProps

# Set while the operator writes settings back, so the update below does not
# overwrite them with the preferences.
_applying = False


def _start_from_defaults(self, context):
    """Turning per-mesh settings on starts them from the add-on preferences."""
    if self.use_mesh_settings and not _applying:
        BuildSettings.from_rna(get_prefs(context)).to_rna(self)


def _live_changed(self, context):
    """Live on: build now (once quiet); off: stop the mesh's update and forget its state."""
    from .live.session import SESSION

    mesh = self.id_data
    if self.live:
        SESSION.mark(mesh.name)
    else:
        SESSION.forget(mesh.name)


class ADFBuildSettings(BuildSettingsProps, bpy.types.PropertyGroup):
    """``Mesh.adf_build``: the settings this mesh's ADF is (re)built with."""

    live: BoolProperty(
        name="Live", default=False, update=_live_changed,
        description="Rebuild this mesh's ADF by itself after every edit (edit mode, sculpt, modifiers, drivers, "
                    "frame changes), in the background, re-sampling only what the edit changed; the overlay "
                    "shows the previous ADF until the update lands",
    )

    use_mesh_settings: BoolProperty(
        name="Per-Mesh Settings", default=False, update=_start_from_defaults,
        description="Build this mesh with its own settings instead of the add-on defaults "
                    "(set by every build, so a rebuild repeats the last one)",
    )

    def apply(self, settings: BuildSettings) -> None:
        """Store ``settings`` and switch to them (without the update copying defaults)."""
        global _applying
        _applying = True
        try:
            settings.to_rna(self)
            self.use_mesh_settings = True
        finally:
            _applying = False


def _redraw(self, context):
    screen = getattr(context, "screen", None)
    for area in getattr(screen, "areas", ()):
        if area.type == "VIEW_3D":
            area.tag_redraw()


def _display_changed(self, context):
    """Show/Mode changed: the Alone mode hides the mesh's own drawing (overlay/visibility.py)."""
    from .overlay import visibility

    visibility.sync(self.id_data)
    _redraw(self, context)


class ADFDisplaySettings(bpy.types.PropertyGroup):
    """``Object.adf_display``: how the GPU preview overlay shows this object's ADF."""

    show: BoolProperty(name="Show ADF", default=False, update=_display_changed,
                       description="Draw the ADF preview of this object in the viewport")
    mode: EnumProperty(name="Mode", update=_display_changed, default="OVER", items=[
        ("OVER", "Over", "Draw the ADF in place of the mesh, over it"),
        ("BESIDE", "Beside", "Draw the ADF next to the mesh"),
        ("ALONE", "Alone", "Draw only the ADF (the mesh is displayed as its bounds meanwhile)"),
    ])
    view: EnumProperty(name="View", update=_redraw, default="SHADED", items=[
        ("SHADED", "Shaded", "Lit surface of the level set"),
        ("ITERATIONS", "Iterations", "Heat map of sphere-tracing steps per pixel"),
        ("LEVELS", "Levels", "Octree level of the cell each ray hit"),
        ("NORMALS", "Normals", "Surface normals as colours"),
        ("OCTREE", "Octree", "Shaded surface with the edges of the octree cells it passes through"),
    ])
    iso: FloatProperty(name="Iso Value", subtype="DISTANCE", default=0.0, update=_redraw,
                       description="Draw the level set distance = iso (an offset surface)")
    eps: FloatProperty(name="Hit Epsilon", subtype="DISTANCE", default=1e-4, min=1e-8, precision=6, update=_redraw,
                       description="A ray hits the surface when the distance is below this")
    max_iterations: IntProperty(name="Max Iterations", default=256, min=1, max=4096, update=_redraw,
                                description="Sphere-tracing steps per ray before giving up")
    safety_factor: FloatProperty(name="Safety Factor", subtype="FACTOR", default=0.9, min=0.05, max=1.0,
                                 update=_redraw,
                                 description="Fraction of the sampled distance each step advances "
                                             "(below 1 compensates the ADF's reconstruction error)")
    normals: EnumProperty(name="Normals", update=_redraw, default="GRADIENT", items=[
        ("GRADIENT", "Gradient", "Gradient of the trilinear field in the cell hit (faceted across cells)"),
        ("SMOOTH", "Smooth", "Interpolated packed normals (needs Normals at build time)"),
    ])
    # Alone mode's bookkeeping (overlay/visibility.py): the object's own Display As, restored later.
    mesh_hidden: BoolProperty(options={"HIDDEN"}, default=False)
    saved_display_type: StringProperty(options={"HIDDEN"}, default="")
