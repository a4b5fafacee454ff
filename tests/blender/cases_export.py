"""Export cases: ADF to Mesh and Export ADF as OpenVDB… in background Blender (bpy module).

Alignment is checked the way a user would meet it: the Volume object Blender
makes of the written file, meshed by Blender's own Volume to Mesh modifier
(no grid nodes: the same works on Blender 4.5), lies where the ADF's zero
level is — no half-voxel shift — and its bounds match the source mesh's.
"""

import numpy as np


def _triangles(mesh):
    mesh.calc_loop_triangles()
    v = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.vertices.foreach_get("co", v)
    t = np.empty(len(mesh.loop_triangles) * 3, np.int32)
    mesh.loop_triangles.foreach_get("vertices", t)
    return v.reshape(-1, 3).astype(np.float64), t.reshape(-1, 3).astype(np.int64)


def _built_monkey(level=5):
    from bpy_helpers import add_monkey, build, fresh_scene

    fresh_scene()
    obj = add_monkey()
    obj.location = (1.0, -2.0, 0.5)
    obj.rotation_euler = (0.3, 0.0, 0.7)
    obj.scale = (1.5, 1.5, 1.5)
    assert build(max_level=level) == {"FINISHED"}
    return obj


def case_export_adf_to_mesh(tmp):
    import bpy
    from bpy_helpers import data_counts, select_only

    from adf_addon.blender import store
    from adf_addon.export.mesh_check import check_mesh

    obj = _built_monkey()
    adf = store.load_adf(obj.data)
    before = data_counts()
    assert bpy.ops.object.adf_to_mesh("INVOKE_DEFAULT") == {"FINISHED"}  # background: synchronous
    new = bpy.context.active_object
    assert new is not obj and new.type == "MESH" and new.name == f"{obj.name} ADF mesh"
    assert list(new.users_collection) == list(obj.users_collection)
    assert np.allclose(np.array(new.matrix_world), np.array(obj.matrix_world))
    v, f = _triangles(new.data)
    checks = check_mesh(v, f)
    assert checks["watertight"] and checks["manifold"] and checks["outward"], checks
    from adf_addon.core import sample

    # On the ADF's zero level, in local space (a dual vertex sits within a fraction of a voxel of it).
    assert np.abs(sample(adf, v)).max() < 0.5 * adf.finest_cell, np.abs(sample(adf, v)).max() / adf.finest_cell
    assert data_counts()["objects"] == before["objects"] + 1

    # One undo step (background mode has no undo stack to step through: ed.undo needs a window).
    assert "UNDO" in bpy.types.OBJECT_OT_adf_to_mesh.bl_options
    assert store.load_adf(obj.data) is not None  # the source and its ADF are untouched

    # An outer shell two finest cells out, fewer triangles at higher adaptivity.
    src = obj
    select_only(src)
    h = adf.finest_cell
    assert bpy.ops.object.adf_to_mesh(iso=2 * h, adaptivity=0.0) == {"FINISHED"}
    v2, f2 = _triangles(bpy.context.active_object.data)
    d = sample(adf, v2)
    assert np.all(np.abs(d - 2 * h) < 0.5 * h), (d.min() / h, d.max() / h)
    select_only(src)
    assert bpy.ops.object.adf_to_mesh(adaptivity=0.6) == {"FINISHED"}
    assert len(bpy.context.active_object.data.polygons) < len(f2)

    # A stale ADF (the mesh changed since the build) is still meshed, with a warning.
    select_only(src)
    src.modifiers.new("Subdivision", "SUBSURF").levels = 1
    bpy.context.view_layer.update()
    assert bpy.ops.object.adf_to_mesh() == {"FINISHED"}


def case_export_to_mesh_errors(tmp):
    import bpy
    from bpy_helpers import add_monkey, data_counts, expect_error, fresh_scene, select_only

    from adf_addon.blender import store

    fresh_scene()
    plain = add_monkey()
    plain.name = "plain"

    before = data_counts()
    expect_error(lambda: bpy.ops.object.adf_to_mesh(), "has no ADF")
    assert data_counts() == before

    obj = add_monkey()
    assert bpy.ops.object.adf_build(max_level=4) == {"FINISHED"}
    before = data_counts()
    expect_error(lambda: bpy.ops.object.adf_to_mesh(iso=100.0), "outside the field's range")
    assert data_counts() == before

    # A damaged ADF: a clear error, nothing created, the stored data untouched.
    stored = np.frombuffer(obj.data[store.KEY]["sample_value"], np.float32)[:-1].copy()
    del obj.data[store.KEY]["sample_value"]  # (assigning over it would not resize it)
    obj.data[store.KEY]["sample_value"] = stored
    expect_error(lambda: bpy.ops.object.adf_to_mesh(), obj.name, "holds")
    assert data_counts() == before
    assert np.array_equal(np.frombuffer(obj.data[store.KEY]["sample_value"], np.float32), stored)

    # Mixed selection: the good ones are meshed, the others reported.
    good = add_monkey()
    assert bpy.ops.object.adf_build(max_level=4) == {"FINISHED"}
    select_only(good, plain)
    assert bpy.ops.object.adf_to_mesh() == {"FINISHED"}
    assert bpy.context.active_object.name.endswith("ADF mesh")


def case_export_vdb_volume(tmp):
    import bpy

    from adf_addon.blender import store
    from adf_addon.export import openvdb_module

    obj = _built_monkey(6)
    adf = store.load_adf(obj.data)
    h = adf.finest_cell
    path = str(tmp / "monkey.vdb")
    assert bpy.ops.object.adf_export_vdb(filepath=path, half_width=3.0) == {"FINISHED"}
    vol_obj = bpy.context.active_object
    assert vol_obj.type == "VOLUME" and vol_obj.name == f"{obj.name} ADF volume"
    # At the source's transform; before 5.0 moved back half a voxel (Blender read voxels as cells then).
    from adf_addon.blender.export_ops import HALF_VOXEL_SHIFT

    local = np.array(obj.matrix_world.inverted() @ vol_obj.matrix_world)
    expected = np.eye(4)
    expected[:3, 3] = -0.5 * h if HALF_VOXEL_SHIFT else 0.0
    assert np.allclose(local, expected, atol=1e-4 * h), (local - expected, bpy.app.version_string)
    assert bpy.path.abspath(vol_obj.data.filepath) == path
    grids = vol_obj.data.grids
    assert grids.is_loaded and "surface" in grids, [g.name for g in grids]
    assert grids["surface"].data_type == "FLOAT"

    # The file read back with openvdb in this very process (Blender's own module).
    vdb = openvdb_module.load()
    grid = vdb.readAll(path)[0][0]
    assert grid.gridClass == vdb.GridClass.LEVEL_SET and abs(grid.transform.voxelSize()[0] - h) < 1e-12 * h

    # Blender's Volume to Mesh (a modifier of a mesh object reading the Volume object), seen from the
    # source's space: exactly OpenVDB's own mesh of the file, on 4.5 and 5.0 alike.
    holder = bpy.data.objects.new("volume mesh", bpy.data.meshes.new("volume mesh"))
    bpy.context.scene.collection.objects.link(holder)
    holder.matrix_world = obj.matrix_world.copy()
    mod = holder.modifiers.new("to mesh", "VOLUME_TO_MESH")
    mod.object = vol_obj
    mod.grid_name = "surface"
    mod.threshold = 0.0
    mod.adaptivity = 0.0
    mod.resolution_mode = "GRID"
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = holder.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        v, _ = _triangles(mesh)
    finally:
        evaluated.to_mesh_clear()
    points = np.asarray(grid.convertToPolygons(0.0, 0.0)[0], np.float64)
    assert len(v) == len(points) > 100
    from scipy.spatial import cKDTree

    gap = cKDTree(points).query(v)[0]
    assert gap.max() < 1e-3 * h, gap.max() / h
    from adf_addon.core import sample

    off = np.abs(sample(adf, v))
    assert np.quantile(off, 0.99) < 0.3 * h and off.max() < 0.6 * h, (np.quantile(off, 0.99) / h, off.max() / h)

    # Bounds: the meshed volume's and the source mesh's agree within one voxel (object space).
    src = np.array([vert.co[:] for vert in obj.data.vertices])
    assert np.all(np.abs(v.min(0) - src.min(0)) <= h) and np.all(np.abs(v.max(0) - src.max(0)) <= h), (
        (v.min(0) - src.min(0)) / h, (v.max(0) - src.max(0)) / h)
    # The Volume object's own bounding box is Blender's box of the grid's 8^3-voxel leaf nodes that
    # hold the band: the mesh's bounds grown by at most the half-width plus one leaf node.
    to_source = np.array(obj.matrix_world.inverted() @ vol_obj.matrix_world)
    box = np.array([c[:] for c in vol_obj.bound_box]) @ to_source[:3, :3].T + to_source[:3, 3]
    assert np.all(box.min(0) <= src.min(0)) and np.all(box.max(0) >= src.max(0))
    slack = (3 + 8) * h
    assert np.all(box.min(0) >= src.min(0) - slack) and np.all(box.max(0) <= src.max(0) + slack), (
        (box.min(0) - src.min(0)) / h, (box.max(0) - src.max(0)) / h)


def case_export_vdb_errors(tmp):
    import os

    import bpy
    from bpy_helpers import add_monkey, data_counts, expect_error, fresh_scene

    fresh_scene()
    add_monkey()
    expect_error(lambda: bpy.ops.object.adf_export_vdb(filepath=str(tmp / "a.vdb")), "has no ADF")
    _built_monkey(4)
    before = data_counts()
    before_volumes = len(bpy.data.volumes)
    expect_error(lambda: bpy.ops.object.adf_export_vdb(filepath=str(tmp / "missing" / "a.vdb")), "does not exist")
    (tmp / "taken.vdb").mkdir()
    expect_error(lambda: bpy.ops.object.adf_export_vdb(filepath=str(tmp / "taken.vdb")), "cannot write")
    assert data_counts() == before and len(bpy.data.volumes) == before_volumes
    assert not (tmp / "missing").exists() and os.listdir(tmp / "taken.vdb") == []
    # Without the Volume object: the file only.
    assert bpy.ops.object.adf_export_vdb(filepath=str(tmp / "only.vdb"), add_volume=False) == {"FINISHED"}
    assert (tmp / "only.vdb").stat().st_size > 0 and len(bpy.data.volumes) == before_volumes


def case_export_panel_and_menus(tmp):
    import bpy
    from bpy_helpers import draw_panels

    _built_monkey(4)
    calls = draw_panels()
    names = {c[1] for c in calls if isinstance(c, tuple) and c[0] == "operator"}
    labels = [c[1] for c in calls if isinstance(c, tuple) and c[0] == "label"]
    assert any(text.startswith("Finest cell (voxel): ") for text in labels), labels
    assert {"object.adf_to_mesh", "object.adf_export_vdb"} <= names, names
    from adf_addon.blender import export_ops

    fns = [getattr(f, "__qualname__", "") for f in bpy.types.VIEW3D_MT_object._dyn_ui_initialize()]
    assert export_ops.draw_object_menu.__qualname__ in fns
    fns = [getattr(f, "__qualname__", "") for f in bpy.types.TOPBAR_MT_file_export._dyn_ui_initialize()]
    assert export_ops.draw_export_menu.__qualname__ in fns


def _fake_modal(op_class, job, **attrs):
    """The operator's own modal/finish/cleanup code on a stand-in instance (background mode has no window)."""
    from types import SimpleNamespace

    import bpy
    from cases_build import MODAL_METHODS, _FakeWindowManager, _FakeWorkspace, stand_in

    op = stand_in(op_class, MODAL_METHODS + ("_ended", "_end", "_verb"))
    op._job, op._timer = job, "timer"
    for name, value in attrs.items():
        setattr(op, name, value)
    context = SimpleNamespace(window_manager=_FakeWindowManager(), workspace=_FakeWorkspace(),
                              view_layer=bpy.context.view_layer)
    return op, context


def case_export_modal_and_esc(tmp):
    """From the UI both operators run in a worker thread polled by timer events; Esc creates nothing."""
    import bpy
    from bpy_helpers import data_counts
    from cases_build import _drive, _event

    from adf_addon.blender import store
    from adf_addon.blender.export_job import ExportJob
    from adf_addon.blender.export_ops import OBJECT_OT_adf_export_vdb as VDB
    from adf_addon.blender.export_ops import OBJECT_OT_adf_to_mesh as ToMesh

    obj = _built_monkey(5)
    adf = store.load_adf(obj.data)

    # ADF to Mesh: a full modal run, then Esc before the worker's first progress report.
    job = ExportJob(ToMesh.make_work([(obj.name, adf)], 0.0, 0.1))
    op, context = _fake_modal(ToMesh, job, _errors=[])
    assert op.modal(context, _event("MOUSEMOVE")) == {"PASS_THROUGH"}
    assert op.modal(context, _event("A", "PRESS")) == {"RUNNING_MODAL"}
    job.start()
    assert _drive(op, context) == {"FINISHED"}
    assert bpy.context.view_layer.objects.active.name == f"{obj.name} ADF mesh"
    wm = context.window_manager
    assert wm.progress and wm.timers_removed == 1 and wm.ended == 1 and context.workspace.texts[-1] is None

    counts = data_counts()
    job = ExportJob(ToMesh.make_work([(obj.name, adf)], 0.0, 0.1))
    op, context = _fake_modal(ToMesh, job, _errors=[])
    assert op.modal(context, _event("ESC", "PRESS")) == {"RUNNING_MODAL"}
    job.start()
    assert _drive(op, context) == {"CANCELLED"} and data_counts() == counts
    assert any("cancelled" in msg for _, msg in op.reports), op.reports

    # Export as OpenVDB: modal run adds the Volume; Esc writes no file and adds nothing.
    path = str(tmp / "modal.vdb")
    job = ExportJob(VDB.make_work(adf, path, 3.0))
    op, context = _fake_modal(VDB, job, _source_name=obj.name, add_volume=True)
    job.start()
    assert _drive(op, context) == {"FINISHED"}
    assert bpy.context.view_layer.objects.active.type == "VOLUME"
    volumes = len(bpy.data.volumes)
    path = str(tmp / "cancelled.vdb")
    job = ExportJob(VDB.make_work(adf, path, 3.0))
    op, context = _fake_modal(VDB, job, _source_name=obj.name, add_volume=True)
    assert op.modal(context, _event("ESC", "PRESS")) == {"RUNNING_MODAL"}
    job.start()
    assert _drive(op, context) == {"CANCELLED"}
    assert len(bpy.data.volumes) == volumes and not (tmp / "cancelled.vdb").exists()

    # Blender aborting the operator (a file load) stops the worker too.
    job = ExportJob(ToMesh.make_work([(obj.name, adf)], 0.0, 0.1))
    op, context = _fake_modal(ToMesh, job, _errors=[])
    job.start()
    op.cancel(context)
    assert job.done and context.window_manager.timers_removed == 1


def case_export_vdb_relative_path_in_a_saved_file(tmp):
    """In a saved .blend the Volume refers to the file relatively (Blender's default), and still loads."""
    import bpy
    from bpy_helpers import select_only

    obj = _built_monkey(4)
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp / "scene.blend"))
    select_only(obj)
    assert bpy.ops.object.adf_export_vdb(filepath=str(tmp / "rel.vdb")) == {"FINISHED"}
    volume = bpy.context.active_object.data
    assert volume.filepath == "//rel.vdb" and volume.grids.is_loaded, volume.filepath


def case_export_vdb_grid_nodes(tmp):
    """Blender 5.0's grid nodes use the exported Volume at once: Get Named Grid → Grid to Mesh gives
    OpenVDB's own mesh of the file, and Sample Grid returns the ADF's values. (Blender 4.5 has these
    nodes only as an experimental option; the export itself uses none, see the other cases.)"""
    import bpy

    from adf_addon.blender import store
    from adf_addon.core import sample
    from adf_addon.export import openvdb_module

    if bpy.app.version < (5, 0, 0):
        print("grid nodes are experimental before Blender 5.0: skipped")
        return
    obj = _built_monkey(6)
    adf = store.load_adf(obj.data)
    h = adf.finest_cell
    path = str(tmp / "nodes.vdb")
    assert bpy.ops.object.adf_export_vdb(filepath=path) == {"FINISHED"}
    vol_obj = bpy.context.active_object

    holder = bpy.data.objects.new("grid nodes", bpy.data.meshes.new("grid nodes"))
    bpy.context.scene.collection.objects.link(holder)
    holder.matrix_world = vol_obj.matrix_world.copy()
    ng = bpy.data.node_groups.new("grid nodes", "GeometryNodeTree")
    ng.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    ng.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    out = ng.nodes.new("NodeGroupOutput")
    info = ng.nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = vol_obj
    info.transform_space = "RELATIVE"
    get = ng.nodes.new("GeometryNodeGetNamedGrid")
    get.data_type = "FLOAT"
    get.inputs["Name"].default_value = "surface"
    to_mesh = ng.nodes.new("GeometryNodeGridToMesh")
    to_mesh.inputs["Threshold"].default_value = 0.0
    to_mesh.inputs["Adaptivity"].default_value = 0.0
    sampler = ng.nodes.new("GeometryNodeSampleGrid")
    sampler.data_type = "FLOAT"
    sampler.inputs["Interpolation"].default_value = "Trilinear"
    keep = ng.nodes.new("GeometryNodeStoreNamedAttribute")
    keep.data_type = "FLOAT"
    keep.inputs["Name"].default_value = "grid_value"
    ng.links.new(info.outputs["Geometry"], get.inputs["Volume"])
    ng.links.new(get.outputs["Grid"], to_mesh.inputs["Grid"])
    ng.links.new(get.outputs["Grid"], sampler.inputs["Grid"])
    ng.links.new(to_mesh.outputs["Mesh"], keep.inputs["Geometry"])
    ng.links.new(sampler.outputs["Value"], keep.inputs["Value"])
    ng.links.new(keep.outputs["Geometry"], out.inputs["Geometry"])
    holder.modifiers.new("grid nodes", "NODES").node_group = ng

    evaluated = holder.evaluated_get(bpy.context.evaluated_depsgraph_get())
    mesh = evaluated.to_mesh()
    try:
        v, _ = _triangles(mesh)
        values = np.empty(len(mesh.vertices), np.float32)
        mesh.attributes["grid_value"].data.foreach_get("value", values)
    finally:
        evaluated.to_mesh_clear()
    grid = openvdb_module.load().readAll(path)[0][0]
    points = np.asarray(grid.convertToPolygons(0.0, 0.0)[0], np.float64)
    from scipy.spatial import cKDTree

    assert len(v) == len(points) > 100
    assert cKDTree(points).query(v)[0].max() < 1e-3 * h
    # Sample Grid at those vertices: the field the grid was written from there (both trilinear in the same lattice
    # values): the ADF's, with its sheets' and rims' shells a voxel thick (export/sheet_shell.py).
    from adf_addon.export.sheet_shell import export_field

    diff = np.abs(values - sample(export_field(adf), v))
    assert np.median(diff) < 1e-3 * h and np.quantile(diff, 0.99) < 0.05 * h, (np.median(diff) / h,
                                                                              np.quantile(diff, 0.99) / h)
