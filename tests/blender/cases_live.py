"""Live mode through bpy: edits, frame changes and undo update the stored ADF by themselves.

Background mode runs no timers, so the cases call the timer's function (``live.handlers.tick``) the way
Blender would, every 20 ms, and read its own measure of each tick's main-thread time.
"""

from case_marks import heavy


def _settle(mesh_name, timeout=60.0):
    """Tick until the mesh's live state is idle; returns ``(longest tick, longest main-thread CPU time of one)``."""
    import time

    import bpy

    from adf_addon.blender.live import handlers as live
    from adf_addon.blender.live.session import SESSION

    live.TICK_SECONDS.clear()
    live.TICK_CPU_SECONDS.clear()
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        bpy.context.view_layer.update()
        live.tick()
        entry = SESSION.entries.get(mesh_name)
        if entry is not None and entry.job is None and entry.changed_at is None:
            return max(live.TICK_SECONDS), max(live.TICK_CPU_SECONDS)
        time.sleep(0.02)
    raise AssertionError(f"live update of {mesh_name} did not settle in {timeout} s")


def _full_build_of(obj):
    """The core's full build of the object's evaluated mesh with its mesh's settings."""
    import bpy

    from adf_addon.blender.geometry import evaluated_triangles
    from adf_addon.blender.settings import BuildSettings
    from adf_addon.core import Mesh, build

    v, t = evaluated_triangles(obj, bpy.context.evaluated_depsgraph_get())
    return build(Mesh.from_arrays(v, t), BuildSettings.from_rna(obj.data.adf_build).params())


def _same(a, b) -> bool:
    import numpy as np

    return bool(np.array_equal(a.leaf_level, b.leaf_level) and np.array_equal(a.sample_value, b.sample_value)
                and np.array_equal(a.sample_key, b.sample_key))


def _dent(mesh, index, depth):
    import numpy as np

    co = np.empty(len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(-1, 3)
    near = np.linalg.norm(co - co[index], axis=1) < 0.25
    co[near] *= 1.0 - depth
    mesh.vertices.foreach_set("co", co.reshape(-1))
    mesh.update()


@heavy
def case_live_edits_and_undo(tmp):
    """20 edits in a row on a live mesh: after each settles the stored ADF is the full build of the edited mesh
    (incremental after the first), no tick's main-thread work over 20 ms; undo twice brings the two earlier ADFs
    back at once."""
    import bpy
    from bpy_helpers import draw_panels, fresh_scene

    from adf_addon.blender import store
    from adf_addon.blender.live.session import SESSION

    fresh_scene()
    bpy.ops.mesh.primitive_uv_sphere_add(segments=48, ring_count=24)
    assert ("prop", "live") in draw_panels()  # the toggle, under Build
    name = bpy.context.active_object.name
    mesh_name = bpy.context.active_object.data.name
    SESSION.debounce = 0.05
    settings = bpy.data.meshes[mesh_name].adf_build
    settings.use_mesh_settings = True
    settings.max_level = 6
    settings.live = True
    assert ("label", "Live: waiting for the edit to settle") in draw_panels()
    slowest, busiest = _settle(mesh_name)
    first = store.load_adf(bpy.data.meshes[mesh_name])
    assert first is not None and _same(first, _full_build_of(bpy.data.objects[name]))
    bpy.ops.ed.undo_push(message="live on")
    stored, incremental = [], 0
    for i in range(20):
        mesh = bpy.data.meshes[mesh_name]
        _dent(mesh, (37 * i + 11) % len(mesh.vertices), 0.02 + 0.002 * (i % 5))
        bpy.ops.ed.undo_push(message=f"dent {i}")  # as the editing operator would
        wall, cpu = _settle(mesh_name)
        slowest, busiest = max(slowest, wall), max(busiest, cpu)
        adf = store.load_adf(bpy.data.meshes[mesh_name])
        assert _same(adf, _full_build_of(bpy.data.objects[name])), i
        incremental += bool((store.read_header(bpy.data.meshes[mesh_name])["stats"].get("rebuild") or {})
                            .get("incremental"))
        stored.append(adf)
    print("LIVE slowest tick ms", round(1000 * slowest, 2), "main-thread CPU ms", round(1000 * busiest, 2),
          "incremental", incremental, "of 20")
    # The main thread's own work per tick: the bar. (The wall time adds what the OS gives other threads and
    # processes meanwhile: 9-12 ms here alone, up to 23 ms with a benchmark busy on both cores.)
    assert busiest <= 0.020, busiest
    assert incremental >= 15, incremental  # a dent at the sphere's pole moves its bounding box: a full build
    for back in (2, 3):  # the ADFs of the states one and two undo steps back: written at once, no build
        assert bpy.ops.ed.undo() == {"FINISHED"}
        _settle(mesh_name)
        assert SESSION.entries[mesh_name].job is None
        assert _same(store.load_adf(bpy.data.meshes[mesh_name]), stored[-back]), back


def case_live_frame_change_and_stop(tmp):
    """A deforming modifier: each frame change updates the live ADF to that frame's mesh. Turning live off, loading
    a file and disabling the add-on stop the workers and the timer; nothing is written after."""
    import threading

    import bpy
    from bpy_helpers import fresh_scene

    import adf_addon
    from adf_addon.blender import store
    from adf_addon.blender.live import handlers as live
    from adf_addon.blender.live.session import SESSION

    fresh_scene()
    assert bpy.app.timers.is_registered(live.tick)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16)
    obj = bpy.context.active_object
    wave = obj.modifiers.new("wave", "WAVE")
    wave.height, wave.width, wave.speed = 0.2, 0.8, 0.3
    mesh_name, name = obj.data.name, obj.name
    SESSION.debounce = 0.05
    obj.data.adf_build.use_mesh_settings = True
    obj.data.adf_build.max_level = 5
    obj.data.adf_build.live = True
    _settle(mesh_name)
    hashes = set()
    for frame in (3, 9, 15):
        bpy.context.scene.frame_set(frame)
        _settle(mesh_name)
        assert _same(store.load_adf(bpy.data.meshes[mesh_name]), _full_build_of(bpy.data.objects[name])), frame
        hashes.add(store.read_header(bpy.data.meshes[mesh_name])["source_hash"])
    assert len(hashes) == 3
    # Off: the pending update is dropped.
    bpy.context.scene.frame_set(20)
    bpy.context.view_layer.update()
    live.tick()
    bpy.data.meshes[mesh_name].adf_build.live = False
    assert mesh_name not in SESSION.entries
    before = store.read_header(bpy.data.meshes[mesh_name])["source_hash"]
    live.tick()
    assert store.read_header(bpy.data.meshes[mesh_name])["source_hash"] == before
    # A job running when a file loads, or when the add-on is disabled: cancelled and waited for.
    for stop in ("load", "disable"):
        bpy.data.meshes[mesh_name].adf_build.live = True
        bpy.context.scene.frame_set(21 if stop == "load" else 22)
        SESSION.mark(mesh_name, now=0.0)  # due at once
        live.tick()
        if stop == "load":
            bpy.ops.wm.save_as_mainfile(filepath=str(tmp / "live.blend"))
            bpy.ops.wm.open_mainfile(filepath=str(tmp / "live.blend"))
            assert not SESSION.entries
        else:
            adf_addon.unregister()
            assert not bpy.app.timers.is_registered(live.tick) and not SESSION.entries
            adf_addon.register()
    assert not [t for t in threading.enumerate() if t.name == "adf-live" and t.is_alive()]


def case_live_edit_mode(tmp):
    """In edit mode, moved vertices (bmesh, as the editing tools do) update the live ADF to the edited mesh; it
    survives leaving edit mode."""
    import importlib

    import bpy
    from bpy_helpers import fresh_scene

    from adf_addon.blender import store
    from adf_addon.blender.live.session import SESSION

    bmesh = importlib.import_module("bmesh")  # only after bpy: the bpy module provides it
    fresh_scene()
    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16)
    obj = bpy.context.active_object
    name, mesh_name = obj.name, obj.data.name
    SESSION.debounce = 0.05
    obj.data.adf_build.use_mesh_settings = True
    obj.data.adf_build.max_level = 5
    obj.data.adf_build.live = True
    _settle(mesh_name)
    before = store.read_header(bpy.data.meshes[mesh_name])["source_hash"]
    bpy.ops.object.mode_set(mode="EDIT")
    bm = bmesh.from_edit_mesh(obj.data)
    for v in bm.verts:
        if v.co.z > 0.6:
            v.co *= 0.9
    bmesh.update_edit_mesh(obj.data)
    _settle(mesh_name)
    header = store.read_header(bpy.data.meshes[mesh_name])
    assert header["source_hash"] != before
    assert _same(store.load_adf(bpy.data.meshes[mesh_name]), _full_build_of(bpy.data.objects[name]))
    bpy.ops.object.mode_set(mode="OBJECT")
    _settle(mesh_name)
    assert store.read_header(bpy.data.meshes[mesh_name])["source_hash"] == header["source_hash"]
