"""The version-specific paths of adf_addon/blender/versions.py, on the Blender running the case."""


def case_version_specific_paths(tmp):
    """OpenVDB module, grid nodes and ID-property layout answer as measured; a missing module is a clear error."""
    import bpy

    from adf_addon.blender import versions
    from adf_addon.core.errors import ADFError

    vdb = versions.openvdb_module()
    assert vdb.__name__ in versions.OPENVDB_MODULES, vdb.__name__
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

    # Nothing of either name importable: the error says which Blender and what was tried.
    saved = versions.OPENVDB_MODULES
    versions.OPENVDB_MODULES = ("no_such_openvdb",)
    try:
        versions.openvdb_module()
        raise AssertionError("expected ADFError")
    except ADFError as exc:
        assert bpy.app.version_string in str(exc) and "no_such_openvdb" in str(exc), exc
    finally:
        versions.OPENVDB_MODULES = saved

    mesh = bpy.data.meshes.new("keys")
    import adf_addon

    adf_addon.register()
    try:
        mesh.adf_build.max_level = 4
        assert ("adf_build" in mesh.keys()) == versions.props_are_id_properties(), list(mesh.keys())
    finally:
        adf_addon.unregister()
