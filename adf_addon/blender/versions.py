"""What differs between the Blender versions the add-on supports (4.5 LTS to 5.3), in one place.

Each function answers one question the same way on every version, or says
clearly why this Blender cannot do it (an :class:`~adf_addon.core.errors.ADFError`
whose message names the Blender version and what is missing), so an operator
can report it instead of failing with an ``AttributeError`` deep inside.

Measured on bpy 4.5.18, 5.0.1, 5.2.6 and 5.3.1 (``tests/blender/cases_versions.py``):

* Python: 3.11 in 4.5 and 5.0, 3.13 from 5.1 on, with numpy 1.26 and 2.x
  respectively; one extension zip per Python (``scripts/build_extension.py``).
* OpenVDB's Python module is ``openvdb`` in all: OpenVDB 12 in 4.5 and 5.0,
  OpenVDB 13 in 5.2 and 5.3 (the calls the export makes are the same), inside
  Blender's own ``python/lib/python3.x/site-packages``, which is on
  ``sys.path`` in the application but not after ``import bpy`` as a module;
  :mod:`adf_addon.export.openvdb_module` finds it (and ``pyopenvdb`` of older
  builds) and says what it tried when there is none. The Volume object's
  voxel convention is 5.0's from 5.0 on (``export_ops``).
* GPU: 5.2 and later have ``gpu.init()`` for background mode (and refuse
  ``gpu`` calls before it); 5.3 starts on Vulkan where a driver exists, the
  others on OpenGL. The overlay's shaders are the same on both backends
  (``shading.blender_info.init_gpu_background``).
* The SDF grid nodes (``GeometryNodeMeshToSDFGrid``, ``GeometryNodeGridToMesh``)
  exist in both; 4.5 lists them only with the experimental preference
  *New Volume Nodes* (``preferences.experimental.use_new_volume_nodes``),
  5.0 always.
* 4.5 stores ``bpy.props`` values (``Mesh.adf_build``) among a data-block's
  ID properties (``mesh.keys()`` lists ``adf_build``); 5.0 and later keep them apart.
"""

from __future__ import annotations

from ..core.errors import ADFError

#: The grid nodes an SDF-grid code path needs.
GRID_NODES = ("GeometryNodeMeshToSDFGrid", "GeometryNodeGridToMesh")


def version_string() -> str:
    import bpy

    return bpy.app.version_string


def grid_nodes_note() -> str | None:
    """None when the SDF grid nodes are usable as-is; else what the user has to know (or ADFError if absent)."""
    import bpy

    missing = [n for n in GRID_NODES if not hasattr(bpy.types, n)]
    if missing:
        raise ADFError(f"Blender {version_string()} has no {', '.join(missing)} geometry node "
                       "(the SDF grid nodes need Blender 4.5 or later)")
    experimental = bpy.context.preferences.experimental
    if hasattr(experimental, "use_new_volume_nodes") and not experimental.use_new_volume_nodes:
        return (f"Blender {version_string()}: the SDF grid nodes are experimental here; they work, but the Add "
                "menu lists them only with Preferences › Experimental › New Volume Nodes")
    return None


def props_are_id_properties() -> bool:
    """Whether ``bpy.props`` values show among a data-block's ID properties (``keys()``): 4.5 yes, 5.0 no."""
    import bpy

    return bpy.app.version < (5, 0, 0)
