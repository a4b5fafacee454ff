"""Add-on preferences: build defaults, error measurement, GPU budget.

``bl_idname`` must be the add-on's top-level package: ``adf_addon`` from a
checkout, ``bl_ext.<repo>.adf_preview`` when installed as an extension.
"""

from types import SimpleNamespace

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

from .settings import DEFAULT_GPU_LAYOUT, BuildSettings
from .settings_props import BuildSettingsProps

ROOT_PACKAGE = __package__.rpartition(".")[0]
DEFAULT_GPU_MEMORY_MB = 1024.0
DEFAULT_ERROR_POINTS = 20_000
GPU_LAYOUT_ITEMS = [
    ("AUTO", "Automatic", "Bricks of shared 16-bit samples (the smallest, and as fast as Grid) unless Grid is "
                          "smaller (very deep, sparse ADFs)"),
    ("BRICK", "Bricks", "Shared 16-bit samples in small bricks, no hash: about a quarter of Grid's memory"),
    ("GRID", "Grid", "A coarse 3D index of the leaves: about one lookup per query"),
    ("HASH_OPT", "Hash (optimised)", "The seed's spatial hash with probe bounds and jump hints"),
    ("HASH", "Hash", "The seed's spatial hash (about three lookups per query)"),
]
DEFAULT_SCENE_GPU_BUDGET_MB = 1024.0


class ADFPreferences(BuildSettingsProps, bpy.types.AddonPreferences):
    bl_idname = ROOT_PACKAGE

    gpu_memory_mb: FloatProperty(name="GPU Memory Budget (MiB)", min=16.0, default=DEFAULT_GPU_MEMORY_MB,
                                 description="Largest GPU pack the viewport preview uploads")
    error_points: IntProperty(name="Error Samples", min=0, max=10_000_000, default=DEFAULT_ERROR_POINTS,
                              description="Random points at which a build measures its reconstruction error "
                                          "(0: do not measure)")
    gpu_layout: EnumProperty(name="GPU Layout", items=GPU_LAYOUT_ITEMS, default=DEFAULT_GPU_LAYOUT.upper(),
                             description="How the GPU pack finds a point's leaf (used by the next build, or when "
                                         "an ADF without a stored pack is drawn)")
    scene_gpu_budget_mb: FloatProperty(
        name="Scene GPU Budget (MiB)", min=0.0, default=DEFAULT_SCENE_GPU_BUDGET_MB,
        description="Build for View keeps the predicted GPU memory of all the ADFs it plans within this "
                    "(0: no limit); objects with the least screen area are coarsened first")
    store_gpu_pack: BoolProperty(name="Store GPU Pack", default=True,
                                 description="Save the packed GPU textures with the ADF in the .blend "
                                             "(faster preview after loading, larger files)")
    store_gpu_samples: BoolProperty(
        name="Store Quantised Samples", default=False,
        description="Also save the Bricks layout's 16-bit sample textures, which repeat the ADF's own samples: "
                    "about twice the file size, and no re-quantising (about 1 us per cell) when the file is opened")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        col = layout.column(heading="Build Defaults")
        for name in BuildSettings.field_names():
            col.prop(self, name)
        col = layout.column(heading="Build")
        col.prop(self, "error_points")
        col.prop(self, "store_gpu_pack")
        sub = col.column()
        sub.active = self.store_gpu_pack
        sub.prop(self, "store_gpu_samples")
        col = layout.column(heading="Preview")
        col.prop(self, "gpu_memory_mb")
        col.prop(self, "gpu_layout")
        layout.column(heading="Build for View").prop(self, "scene_gpu_budget_mb")


#: What :func:`get_prefs` returns when the add-on was registered without the
#: preferences system (e.g. ``adf_addon.register()`` from a checkout).
DEFAULTS = SimpleNamespace(
    **{k: (v.upper() if isinstance(v, str) else v) for k, v in vars(BuildSettings()).items()},
    gpu_memory_mb=DEFAULT_GPU_MEMORY_MB,
    error_points=DEFAULT_ERROR_POINTS,
    store_gpu_pack=True,
    store_gpu_samples=False,
    gpu_layout=DEFAULT_GPU_LAYOUT.upper(),
    scene_gpu_budget_mb=DEFAULT_SCENE_GPU_BUDGET_MB,
)


def gpu_layout(prefs) -> str:
    """The pack layout ``prefs`` asks for (lower case, as ``adf_addon.gpu.pack`` takes it)."""
    return str(getattr(prefs, "gpu_layout", DEFAULT_GPU_LAYOUT)).lower()


def get_prefs(context=None):
    """The add-on preferences, or :data:`DEFAULTS` when the add-on is not enabled as such."""
    context = context or bpy.context
    addon = context.preferences.addons.get(ROOT_PACKAGE)
    prefs = getattr(addon, "preferences", None)
    return prefs if prefs is not None else DEFAULTS
