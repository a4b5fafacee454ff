"""Is an object's stored ADF present, valid, current? Cached for cheap panel draws.

The expensive part, hashing the evaluated geometry, is cached per object and
dropped when the depsgraph reports a geometry update of that object (or of
any mesh: mesh edits also flag every object that uses it), on undo/redo and on
file load. Settings are compared directly, they are a few values.
"""

from __future__ import annotations

from dataclasses import dataclass

from bpy.app.handlers import persistent

from ..core.errors import StorageError
from . import store
from .geometry import evaluated_triangles, updated_originals
from .settings import BuildSettings, geometry_hash

#: object pointer -> geometry hash of its evaluated mesh.
_geometry_cache: dict[int, str] = {}

NONE, OK, STALE, CORRUPT, BAKED = "NONE", "OK", "STALE", "CORRUPT", "BAKED"


@dataclass
class Status:
    """``state`` is NONE, OK, STALE, CORRUPT or BAKED (an operation stack's bake, not of the mesh); ``message``
    says why; ``header`` when readable."""

    state: str
    message: str
    header: dict | None = None


def cached_geometry_hash(obj, depsgraph) -> str:
    key = obj.as_pointer()
    value = _geometry_cache.get(key)
    if value is None:
        value = _geometry_cache[key] = geometry_hash(*evaluated_triangles(obj, depsgraph))
    return value


def resolved_settings(mesh, prefs) -> BuildSettings:
    """The settings a rebuild of ``mesh`` would use: its own ones if enabled, else the defaults."""
    owner = mesh.adf_build if mesh.adf_build.use_mesh_settings else prefs
    return BuildSettings.from_rna(owner)


def object_status(obj, depsgraph, prefs) -> Status:
    """The state of ``obj``'s ADF (on its mesh data-block). Never raises StorageError."""
    mesh = obj.data
    try:
        header = store.read_header(mesh)
    except StorageError as exc:
        return Status(CORRUPT, str(exc))
    if header is None:
        return Status(NONE, "No ADF")
    if store.is_baked(header):
        return Status(BAKED, "Baked from an operation stack: not from the mesh (Build ADF leaves it)", header)
    if header.get("geometry_hash") != cached_geometry_hash(obj, depsgraph):
        return Status(STALE, "Stale: the mesh changed since the build", header)
    if header.get("settings") != resolved_settings(mesh, prefs).canonical():
        return Status(STALE, "Stale: the build settings changed", header)
    return Status(OK, "Up to date", header)


def remember(obj, value: str) -> None:
    """Record a geometry hash just computed elsewhere (the operator)."""
    _geometry_cache[obj.as_pointer()] = value


@persistent
def on_depsgraph_update(scene, depsgraph):
    import bpy

    for original in updated_originals(depsgraph):
        if isinstance(original, bpy.types.Mesh):
            _geometry_cache.clear()
            return
        _geometry_cache.pop(original.as_pointer(), None)


@persistent
def clear_cache(*_args):
    _geometry_cache.clear()
    _view_cache.clear()
    _mesh_cache.clear()


# ------------------------------------------------------- view-built ADFs
#: A view-built ADF is *coarser than this view needs* when its near-surface error, projected from the
#: current view, exceeds this multiple of the pixel error it was planned to (the plan's own tolerance:
#: the issue's 1.5 px for 1 px), and *finer than needed* when the view's demand (pixels per local unit)
#: fell to this fraction of the one it was built for or below (a view build would pick a coarser level:
#: the model's error halves per level).
COARSER_FACTOR = 1.5
FINER_FACTOR = 0.5
#: (object pointer, geometry hash, camera and world bytes) -> mark; a handful of entries (active object).
_view_cache: dict = {}
_mesh_cache: dict = {}


def view_mark(obj, context, header: dict) -> tuple[str, str] | None:
    """``(icon, text)`` comparing a view-built ADF with what the current view needs (None: not view-built).

    The current view is the scene camera (or, for ADFs built *From Viewport*,
    the viewport the panel is drawn in); the object's own placement is
    checked, with the planner's rules (``planning.view.see``).
    """
    import numpy as np

    from ..core.mesh import Mesh
    from ..planning import view as view_plan
    from .cameras import as_matrix, camera_key, scene_camera, viewport_camera

    built = ((header or {}).get("stats") or {}).get("view")
    if not isinstance(built, dict):
        return None
    depsgraph = context.evaluated_depsgraph_get()
    try:
        if built.get("source") == "viewport" and getattr(getattr(context, "space_data", None), "region_3d", None):
            camera = viewport_camera(context)
        else:
            camera = scene_camera(context.scene, depsgraph)
    except Exception as exc:  # noqa: BLE001 - no camera: say so, the panel goes on
        return ("INFO", f"Cannot compare with the view: {exc}")
    world = as_matrix(obj.matrix_world)
    if built.get("varying"):
        # Its level varies across it for one view: the same view fits, another one is refined by Build for View.
        if built.get("camera") == camera_key(camera):
            return ("CHECKMARK", "Built for this view (its level varies across it)")
        return ("INFO", "Built for another view: Build for View refines the regions whose level changes")
    geometry = cached_geometry_hash(obj, depsgraph)
    key = (obj.as_pointer(), geometry, camera.view.tobytes(), camera.projection.tobytes(), camera.width,
           camera.height, world.tobytes())
    if key in _view_cache:
        return _view_cache[key]
    queries = _mesh_cache.get((obj.as_pointer(), geometry))
    if queries is None:  # the mesh, its samples and its distance tree, kept while the camera moves
        vertices, triangles = evaluated_triangles(obj, depsgraph)
        queries = view_plan.MeshQueries(Mesh.from_arrays(vertices.astype(np.float64), triangles), samples=256)
        _mesh_cache.clear()
        _mesh_cache[(obj.as_pointer(), geometry)] = queries
    seen = view_plan.see(view_plan.SceneObject(obj.name, queries.mesh, world), camera, queries=queries)
    if len(_view_cache) > 16:
        _view_cache.clear()
    _view_cache[key] = mark = _mark(seen, built)
    return mark


def _mark(seen, built: dict) -> tuple[str, str]:
    if not seen.visible:
        return ("INFO", f"Not seen from this view ({seen.reason})")
    demand = float(built.get("px_per_local") or 0.0)
    planned = float(built.get("planned_pixel_error") or built.get("pixel_error") or 1.0)
    px_built = built.get("measured_pixel_error")
    if not isinstance(px_built, (int, float)):
        px_built = built.get("predicted_pixel_error") or planned
    now = px_built * seen.px_per_local / demand if demand > 0 else float("inf")
    if now > COARSER_FACTOR * planned:
        return ("ERROR", f"Coarser than this view needs: ~{now:.2f} px now (built for {planned:.2g} px)")
    if seen.px_per_local <= FINER_FACTOR * demand:
        return ("INFO", f"Finer than this view needs ({demand / seen.px_per_local:.1f}x): Build for View "
                        "would save memory")
    return ("CHECKMARK", f"Fits this view: ~{now:.2f} px")
