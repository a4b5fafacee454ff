"""The build settings as ``bpy.props`` annotations, shared by the operator, the preferences and each mesh.

:class:`BuildSettingsProps` is a mixin: its annotations are what the Build
operator, ``Mesh.adf_build`` (:mod:`.props`) and the add-on preferences
(:mod:`.prefs`) declare, so the three can never disagree on names, ranges or
defaults (the defaults are :class:`.settings.BuildSettings`'s). It imports
neither of its users.
"""

from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

from .settings import BuildSettings

_D = BuildSettings()

KIND_ITEMS = [
    ("SURFACE", "Surface", "Error bounded near the surface, relative to the distance elsewhere"),
    ("BOUNDARY", "Boundary", "Refine only cells the surface crosses"),
    ("GLOBAL", "Global", "Error bounded everywhere in the domain"),
]
ERROR_MODE_ITEMS = [
    ("AUTO", "Automatic", "Subdivision threshold of 1/1000 of the domain size"),
    ("ERROR", "Threshold", "Subdivide cells whose estimated error exceeds this distance"),
    ("TARGET", "Target", "Use the coarsest level whose error is below this distance (Max Level is the ceiling)"),
]


class BuildSettingsProps:
    """Build parameters (mixin of the operator, the mesh settings and the preferences)."""

    kind: EnumProperty(name="Kind", items=KIND_ITEMS, default=_D.kind.upper(),
                       description="Which cells are refined")
    max_level: IntProperty(name="Max Level", min=0, max=12, soft_max=10, default=_D.max_level,
                           description="Deepest octree level (the finest cell is the domain / 2^level)")
    error_mode: EnumProperty(name="Error", items=ERROR_MODE_ITEMS, default=_D.error_mode.upper(),
                             description="How the subdivision error is chosen")
    error: FloatProperty(name="Distance", subtype="DISTANCE", min=1e-9, default=_D.error, precision=5, step=0.01,
                         description="Error threshold or target, in the object's local space")
    surface_tolerance: FloatProperty(name="Surface Tolerance", subtype="FACTOR", min=0.0, max=1.0,
                                     default=_D.surface_tolerance,
                                     description="Surface ADFs: tolerated error as a fraction of the distance "
                                                 "away from the surface")
    max_memory_mb: FloatProperty(name="Memory Budget (MiB)", min=1.0, soft_max=65536.0, default=_D.max_memory_mb,
                                 description="Refinement stops where the ADF and its build cache would exceed this")
    normals: BoolProperty(name="Normals", default=_D.normals,
                          description="Also pack a normals texture for the GPU preview's smooth shading")
    crack_free: BoolProperty(name="Crack-Free", default=_D.crack_free,
                             description="Make the field continuous where coarse and fine cells meet (no cracks "
                                         "between levels; no extra memory, slightly larger error there)")
    sheets: BoolProperty(name="Sheets", default=_D.sheets,
                         description="Give zero-thickness and sub-cell-thin parts (planes, cards, capes) a thin "
                                     "closed shell so they show up; closed parts away from them are unchanged")
    thickness: FloatProperty(name="Thickness", subtype="DISTANCE", min=0.0, default=_D.thickness, precision=5,
                             step=0.01,
                             description="Full thickness of the sheets' shell in the object's local space "
                                         "(0: automatic, 0.05 finest cell: thin even seen edge-on)")


def skip_save(annotations: dict) -> dict:
    """Copies of bpy property definitions with ``SKIP_SAVE`` added.

    For the operator: otherwise Blender would pre-set every property from the
    last run, and an unset property is how the operator knows to use the
    mesh's own settings.
    """
    out = {}
    for name, deferred in annotations.items():
        keywords = dict(deferred.keywords)
        keywords["options"] = set(keywords.get("options", set())) | {"SKIP_SAVE"}
        out[name] = deferred.function(**keywords)
    return out
