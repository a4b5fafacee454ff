"""The version-specific paths of adf_addon/blender/versions.py, on the Blender running the case."""


#: OpenVDB major version bundled by each tested Blender (bpy wheels 4.5.18, 5.0.1, 5.2.6, 5.3.1).
OPENVDB_MAJOR = {(4, 5): 12, (5, 0): 12, (5, 2): 13, (5, 3): 13}


def case_version_specific_paths(tmp):
    """OpenVDB module, grid nodes and ID-property layout answer as measured on this Blender."""
    import sys

    import bpy

    from adf_addon.blender import versions
    from adf_addon.export import openvdb_module

    vdb = openvdb_module.load()
    assert vdb.__name__ in ("openvdb", "pyopenvdb"), vdb.__name__
    # Measured: 4.5 LTS and 5.0 bundle OpenVDB 12, 5.2 LTS and 5.3 OpenVDB 13 (same Python API for ours).
    major = OPENVDB_MAJOR[bpy.app.version[:2]]
    assert openvdb_module.version().startswith(f"{major}."), (bpy.app.version_string, openvdb_module.version())
    # In the bpy wheel it sits in Blender's own site-packages of this Python (python3.11 or python3.13).
    where = f"python{sys.version_info[0]}.{sys.version_info[1]}"
    assert where in vdb.__file__ or "site-packages" not in vdb.__file__, vdb.__file__
    print(f"VERSIONS Blender {bpy.app.version_string}: OpenVDB {openvdb_module.version()} from {vdb.__file__}")
    grid = vdb.createLevelSetSphere(radius=1.0, voxelSize=0.1)
    assert grid.activeVoxelCount() > 0
    path = tmp / "sphere.vdb"
    vdb.write(str(path), grids=[grid])
    assert path.stat().st_size > 0

    note = versions.grid_nodes_note()
    experimental = bpy.context.preferences.experimental
    if bpy.app.version < (5, 0, 0):
        assert hasattr(experimental, "use_new_volume_nodes")
        assert note and "experimental" in note and bpy.app.version_string in note, note
        experimental.use_new_volume_nodes = True
        assert versions.grid_nodes_note() is None
        experimental.use_new_volume_nodes = False
    else:
        assert note is None, note
    tree = bpy.data.node_groups.new("grid-nodes", "GeometryNodeTree")
    for name in versions.GRID_NODES:
        assert tree.nodes.new(name).bl_idname == name
    bpy.data.node_groups.remove(tree)

    mesh = bpy.data.meshes.new("keys")
    import adf_addon

    adf_addon.register()
    try:
        mesh.adf_build.max_level = 4
        assert ("adf_build" in mesh.keys()) == versions.props_are_id_properties(), list(mesh.keys())
    finally:
        adf_addon.unregister()
