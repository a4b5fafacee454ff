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
from .geometry import evaluated_triangles
from .settings import BuildSettings, geometry_hash

#: object pointer -> geometry hash of its evaluated mesh.
_geometry_cache: dict[int, str] = {}

NONE, OK, STALE, CORRUPT = "NONE", "OK", "STALE", "CORRUPT"


@dataclass
class Status:
    """``state`` is NONE, OK, STALE or CORRUPT; ``message`` says why; ``header`` when readable."""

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

    for update in depsgraph.updates:
        if not update.is_updated_geometry:
            continue
        original = update.id.original
        if isinstance(original, bpy.types.Mesh):
            _geometry_cache.clear()
            return
        _geometry_cache.pop(original.as_pointer(), None)


@persistent
def clear_cache(*_args):
    _geometry_cache.clear()
