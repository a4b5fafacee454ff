"""Build cases: real meshes, modifiers, hash skip, stale marker, cancel, errors, delete."""

import math


def _stats_ok(mesh):
    from adf_addon.blender import store

    header = store.read_header(mesh)
    stats = header["stats"]
    assert stats["leaves"] > 0 and stats["samples"] > 0 and stats["cells"] >= stats["leaves"], stats
    assert stats["bytes_total"] > 0 and stats["build_seconds"] > 0, stats
    assert stats["max_error"] is not None and math.isfinite(stats["max_error"]), stats
    assert header["adf"]["max_level"] == stats["max_level"]
    return header


def _check_reconstruction(obj, adf):
    """The stored ADF is ~zero at the mesh's own vertices (object space)."""
    import numpy as np

    from adf_addon.core import sample

    v = np.array([vert.co[:] for vert in obj.data.vertices])
    d = np.abs(sample(adf, v))
    assert d.max() < 0.02 * adf.size, (d.max(), adf.size)


def case_build_suzanne(tmp):
    import bpy
    from bpy_helpers import add_monkey, build, fresh_scene, state_of

    from adf_addon.blender import status, store

    fresh_scene()
    obj = add_monkey()
    assert build() == {"FINISHED"}
    header = _stats_ok(obj.data)
    assert header["stats"]["max_level"] == 5
    adf = store.load_adf(obj.data)
    assert adf.leaf_count == header["stats"]["leaves"]
    _check_reconstruction(obj, adf)
    assert state_of(obj).state == status.OK
    assert obj.data.adf_build.use_mesh_settings and obj.data.adf_build.max_level == 5

    # The GPU pack, when the packer exists, is stored and reads back equal to a fresh pack.
    try:
        from adf_addon.gpu.pack import pack
    except ImportError:
        pack = None
    if pack is not None:
        stored = store.load_pack(obj.data, copy=True)
        assert stored is not None
        # The default layout (auto) stores bricks: the smallest, frames no slower than grid's
        # (docs/benchmarks/gpu-memory.md; grid itself beat the seed's hash in docs/benchmarks/render.md).
        assert stored.extra["layout"] == "brick"
        fresh = pack(adf, layout="brick")
        assert set(stored.textures) == set(fresh.textures)
        for name, tex in fresh.textures.items():
            assert stored.textures[name].dtype == tex.dtype and stored.textures[name].shape == tex.shape
            assert stored.textures[name].tobytes() == tex.tobytes(), name
        assert stored.uniforms == fresh.uniforms
        assert stored.extra["layout"] == fresh.layout
        # The sublevel boxes the tracer starts its rays at travel with the pack (JSON rows in its header).
        assert stored.extra["trace_bounds"] == fresh.trace_bounds and len(fresh.trace_bounds) > 1

    # In background mode INVOKE_DEFAULT (what a button does) builds synchronously too.
    assert bpy.ops.object.adf_build("INVOKE_DEFAULT", max_level=4) == {"FINISHED"}
    assert store.read_header(obj.data)["stats"]["max_level"] == 4

    # Object transforms do not touch the object-space ADF.
    obj.scale = (2.0, 2.0, 2.0)
    obj.location = (1.0, 2.0, 3.0)
    bpy.context.view_layer.update()
    assert state_of(obj).state == status.OK

    # Modifiers are part of the evaluated geometry: stale, then rebuilt from the evaluated triangles.
    obj.modifiers.new("Subdivision", "SUBSURF").levels = 1
    bpy.context.view_layer.update()
    assert state_of(obj).state == status.STALE
    assert build(max_level=4) == {"FINISHED"}
    info = store.read_header(obj.data)["adf"]["info"]["mesh"]
    assert info["faces"] + sum(info["repairs"].values()) > 4 * 500, info  # Suzanne has 968 triangles
    assert state_of(obj).state == status.OK

    # A saved .blend's pack header names the layout: the default's choice, brick.
    if pack is not None:
        import json

        path = tmp / "layout.blend"
        name = obj.name
        bpy.ops.wm.save_as_mainfile(filepath=str(path))
        bpy.ops.wm.open_mainfile(filepath=str(path))
        header = json.loads(bpy.data.objects[name].data[store.KEY][store.PACK_KEY][store.HEADER_KEY])
        assert header["extra"]["layout"] == "brick", header["extra"]


def case_build_spot(tmp):
    from bpy_helpers import add_shared_mesh, build, fresh_scene, state_of

    from adf_addon.blender import status, store

    fresh_scene()
    obj = add_shared_mesh("spot.obj")
    assert build() == {"FINISHED"}
    header = _stats_ok(obj.data)
    mesh_info = header["adf"]["info"]["mesh"]
    assert mesh_info["faces"] + sum(mesh_info["repairs"].values()) == 5856, mesh_info
    _check_reconstruction(obj, store.load_adf(obj.data))
    assert state_of(obj).state == status.OK


def case_hash_skip(tmp):
    import bpy
    from bpy_helpers import add_monkey, build, fresh_scene, snapshot, state_of

    from adf_addon.blender import status, store

    fresh_scene()
    obj = add_monkey()
    assert build() == {"FINISHED"}
    first = snapshot(obj.data)
    assert build() == {"FINISHED"}  # "up to date": nothing rewritten
    assert snapshot(obj.data) == first
    assert bpy.ops.object.adf_build() == {"FINISHED"}  # no arguments: the mesh's own settings (level 5)
    assert snapshot(obj.data) == first

    assert build(max_level=4) == {"FINISHED"}  # other parameters: rebuilt
    assert store.read_header(obj.data)["stats"]["max_level"] == 4
    second = snapshot(obj.data)
    obj.data.adf_build.max_level = 5  # editing the mesh settings makes it stale ...
    assert state_of(obj).state == status.STALE and "settings" in state_of(obj).message
    assert bpy.ops.object.adf_build() == {"FINISHED"}  # ... and a plain rebuild uses them
    assert snapshot(obj.data) != second and state_of(obj).state == status.OK
    # Same geometry and settings as the first build: the same ADF, bit for bit (stats timings aside).
    assert {k: v for k, v in snapshot(obj.data).items() if k != "header"} == \
        {k: v for k, v in first.items() if k != "header"}


def case_stale_marker_cache(tmp):
    import bpy
    from bpy_helpers import add_monkey, build, fresh_scene, state_of

    from adf_addon.blender import status

    fresh_scene()
    obj = add_monkey()
    build()
    calls = []
    original = status.evaluated_triangles

    def counting(*args):
        calls.append(1)
        return original(*args)

    status.evaluated_triangles = counting
    try:
        assert state_of(obj).state == status.OK
        hashed = len(calls)  # 0 or 1: writing the build's settings may count as a mesh update
        assert hashed <= 1
        for _ in range(5):  # panel redraws without changes: no re-hash
            assert state_of(obj).state == status.OK
        assert len(calls) == hashed, "the geometry hash should have been cached"
        co = obj.data.vertices[0].co.copy()
        obj.data.vertices[0].co.x += 0.25
        obj.data.update()
        bpy.context.view_layer.update()  # fires depsgraph_update_post
        st = state_of(obj)
        assert st.state == status.STALE and "mesh changed" in st.message, st
        assert state_of(obj).state == status.STALE and len(calls) == hashed + 1
        obj.data.vertices[0].co = co  # back to the built geometry: up to date again
        obj.data.update()
        bpy.context.view_layer.update()
        assert state_of(obj).state == status.OK and len(calls) == hashed + 2
    finally:
        status.evaluated_triangles = original


def _task_for(obj, level):
    import bpy

    from adf_addon.blender.geometry import evaluated_triangles
    from adf_addon.blender.job import BuildTask
    from adf_addon.blender.settings import BuildSettings, geometry_hash, source_hash

    v, t = evaluated_triangles(obj, bpy.context.evaluated_depsgraph_get())
    settings = BuildSettings(max_level=level)
    g = geometry_hash(v, t)
    return BuildTask(obj.data.name, v, t, settings, g, source_hash(g, settings), error_points=1000)


def case_cancel_leaves_scene_unchanged(tmp):
    from bpy_helpers import add_monkey, build, data_counts, fresh_scene, snapshot, state_of

    from adf_addon.blender import status
    from adf_addon.blender.job import BuildCancelled, BuildJob

    fresh_scene()
    obj = add_monkey()
    build(max_level=4)
    before, counts = snapshot(obj.data), data_counts()
    settings_before = (obj.data.adf_build.max_level, obj.data.adf_build.use_mesh_settings)

    # Synchronous: the progress callback cancels after a few reports.
    reports = []

    def cancel_soon(phase, fraction):
        reports.append(phase)
        if len(reports) >= 3:
            raise BuildCancelled()

    job = BuildJob([_task_for(obj, 7)])
    assert job.run(progress=cancel_soon) == [] and job.cancelled and len(reports) == 3

    # Threaded, as the modal operator runs it: cancel while the worker builds.
    job = BuildJob([_task_for(obj, 8)])
    job.start()
    job.cancel()
    assert job.join(timeout=60.0), "the worker did not stop"
    assert job.cancelled and job.results == [] and job.exception is None

    assert snapshot(obj.data) == before and data_counts() == counts
    assert (obj.data.adf_build.max_level, obj.data.adf_build.use_mesh_settings) == settings_before
    assert state_of(obj).state == status.OK


def case_failed_rebuild_keeps_previous(tmp):
    from bpy_helpers import add_monkey, build, expect_error, fresh_scene, snapshot

    fresh_scene()
    obj = add_monkey()
    build()
    before = snapshot(obj.data)
    for v in obj.data.vertices:  # every face collapses to a point: the core refuses the mesh
        v.co = (0.0, 0.0, 0.0)
    obj.data.update()
    expect_error(lambda: build(max_level=4), "Suzanne", "zero area")
    assert snapshot(obj.data) == before


def case_selection_errors(tmp):
    import bpy
    from bpy_helpers import add_mesh_object, add_monkey, build, expect_error, fresh_scene, select_only

    from adf_addon.blender import store

    fresh_scene()
    expect_error(build, "Select one or more mesh objects")
    bpy.ops.object.empty_add()
    empty = bpy.context.active_object
    bpy.ops.object.camera_add()
    camera = bpy.context.active_object
    select_only(empty, camera)
    expect_error(build, "needs mesh objects", empty.name, camera.name)

    monkey = add_monkey()
    select_only(monkey, empty)  # mixed: the mesh is built, the empty skipped with a warning
    assert build() == {"FINISHED"} and store.read_header(monkey.data) is not None

    flat = add_mesh_object("Edges", [(0, 0, 0), (1, 0, 0), (0, 1, 0)], [])
    expect_error(build, "no faces")
    assert store.read_header(flat.data) is None

    select_only(monkey)
    bpy.ops.object.mode_set(mode="EDIT")
    assert not bpy.ops.object.adf_build.poll()  # edit-mode undo would not cover the ADF
    bpy.ops.object.mode_set(mode="OBJECT")
    assert bpy.ops.object.adf_build.poll()


def case_linked_duplicates_share(tmp):
    import bpy
    from bpy_helpers import add_monkey, build, fresh_scene, select_only, snapshot, state_of

    from adf_addon.blender import status

    fresh_scene()
    obj = add_monkey()
    build()
    bpy.ops.object.duplicate(linked=True)
    twin = bpy.context.active_object
    assert twin is not obj and twin.data == obj.data
    assert state_of(twin).state == status.OK
    before = snapshot(obj.data)
    select_only(obj, twin)
    assert build() == {"FINISHED"} and snapshot(obj.data) == before  # one mesh: one (up to date) ADF


def case_identical_meshes_built_once(tmp):
    """Three Suzannes and two UV spheres added one by one (five meshes): one Build ADF builds each geometry once
    and stores the same ADF in every copy; a copy changed before the build gets its own."""
    import bpy
    import numpy as np
    from bpy_helpers import add_monkey, build, fresh_scene, select_only

    from adf_addon.blender import store

    fresh_scene()
    monkeys = [add_monkey() for _ in range(3)]
    spheres = []
    for _ in range(2):
        bpy.ops.mesh.primitive_uv_sphere_add()
        spheres.append(bpy.context.active_object)
    changed = add_monkey()
    changed.data.vertices[0].co.x += 0.1
    objects = monkeys + spheres + [changed]
    assert len({o.data.name for o in objects}) == 6
    select_only(*objects)
    assert build(max_level=4) == {"FINISHED"}
    headers = [store.read_header(o.data) for o in objects]
    adfs = [store.load_adf(o.data) for o in objects]
    assert len({h["source_hash"] for h in headers[:3]}) == 1 and len({h["source_hash"] for h in headers[3:5]}) == 1
    for group in ((0, 1, 2), (3, 4)):
        for i in group[1:]:
            assert np.array_equal(adfs[i].sample_value, adfs[group[0]].sample_value)
            assert headers[i]["stats"] == headers[group[0]]["stats"]
    assert headers[5]["source_hash"] != headers[0]["source_hash"]  # its own build
    assert not np.array_equal(adfs[5].sample_value, adfs[0].sample_value)


def case_delete(tmp):
    import bpy
    from bpy_helpers import add_monkey, build, fresh_scene

    from adf_addon.blender import store

    fresh_scene()
    obj = add_monkey()
    build()
    assert store.KEY in obj.data.keys()
    assert bpy.ops.object.adf_delete() == {"FINISHED"}
    assert store.KEY not in obj.data.keys()
    assert bpy.ops.object.adf_delete() == {"CANCELLED"}


class _FakeWindowManager:
    def __init__(self):
        self.progress, self.timers_removed, self.ended = [], 0, 0

    def progress_update(self, value):
        self.progress.append(value)

    def event_timer_remove(self, timer):
        self.timers_removed += 1

    def progress_end(self):
        self.ended += 1


class _FakeWorkspace:
    def __init__(self):
        self.texts = []

    def status_text_set(self, text):
        self.texts.append(text)


#: The modal scaffolding every stand-in operator needs (``modal.ModalJobMixin`` and the operator's loop).
MODAL_METHODS = ("modal", "cancel", "_poll_job", "_end_modal", "_stop_job", "_status", "_finish")


def stand_in(op_class, names):
    """A plain object with ``op_class``'s own attributes ``names`` (looked up along its MRO, as Python would)
    and a ``report`` collecting ``(kind, message)`` in ``.reports``: the operator's code without registering it."""
    attrs = {n: next(k.__dict__[n] for k in op_class.__mro__ if n in k.__dict__) for n in names}
    attrs["report"] = lambda self, kind, message: self.reports.append((next(iter(kind)), message))
    op = type(f"Fake{op_class.__name__}", (), attrs)()
    op.reports = []
    return op


def _fake_modal_operator(job, prepared):
    """The operator's own modal/finish/cleanup code on a stand-in instance (background mode has no window)."""
    from types import SimpleNamespace

    from adf_addon.blender.operators import OBJECT_OT_adf_build as Op

    op = stand_in(Op, MODAL_METHODS + ("_built", "_running_text"))
    op._job, op._prepared, op._timer = job, prepared, "timer"
    context = SimpleNamespace(window_manager=_FakeWindowManager(), workspace=_FakeWorkspace())
    return op, context


def _event(kind, value="NOTHING"):
    from types import SimpleNamespace

    return SimpleNamespace(type=kind, value=value)


def _drive(op, context, first=None, limit=120.0):
    """Send ``first`` (if any), then timer events until the operator stops running."""
    import time

    if first is not None:
        assert op.modal(context, first) == {"RUNNING_MODAL"}
    t0 = time.monotonic()
    while time.monotonic() - t0 < limit:
        result = op.modal(context, _event("TIMER"))
        if result != {"RUNNING_MODAL"}:
            return result
        time.sleep(0.02)
    raise AssertionError("modal build did not finish")


def case_modal_build_and_cancel(tmp):
    from bpy_helpers import add_monkey, build, data_counts, fresh_scene, snapshot, state_of

    from adf_addon.blender import status, store
    from adf_addon.blender.job import BuildJob
    from adf_addon.blender.operators import Prepared

    fresh_scene()
    obj = add_monkey()

    # A full modal run: the worker builds, timer events poll, the main thread writes at the end.
    job = BuildJob([_task_for(obj, 5)])
    op, context = _fake_modal_operator(job, Prepared(tasks=job.tasks))
    assert op.modal(context, _event("MOUSEMOVE")) == {"PASS_THROUGH"}  # view navigation stays possible
    assert op.modal(context, _event("A", "PRESS")) == {"RUNNING_MODAL"}  # anything else is held back
    job.start()
    assert _drive(op, context) == {"FINISHED"}
    assert store.read_header(obj.data)["stats"]["max_level"] == 5 and state_of(obj).state == status.OK
    wm = context.window_manager
    assert wm.progress and wm.timers_removed == 1 and wm.ended == 1 and context.workspace.texts[-1] is None
    assert any(kind == "INFO" and "Built ADF" in msg for kind, msg in op.reports), op.reports

    # Esc: the worker stops, nothing is written.
    build(max_level=4)
    before, counts = snapshot(obj.data), data_counts()
    job = BuildJob([_task_for(obj, 8)])
    op, context = _fake_modal_operator(job, Prepared(tasks=job.tasks))
    job.start()
    assert _drive(op, context, first=_event("ESC", "PRESS")) == {"CANCELLED"}
    assert snapshot(obj.data) == before and data_counts() == counts
    assert any("cancelled" in msg for _, msg in op.reports), op.reports
    assert context.window_manager.timers_removed == 1 and context.workspace.texts[-1] is None

    # Blender aborting the operator (e.g. a file load) also stops the worker.
    job = BuildJob([_task_for(obj, 8)])
    op, context = _fake_modal_operator(job, Prepared(tasks=job.tasks))
    job.start()
    op.cancel(context)
    assert job.done and context.window_manager.timers_removed == 1
    assert snapshot(obj.data) == before


def case_build_to_target(tmp):
    """The panel's target field picks level and threshold with the trade-off model; the panel shows both."""
    from bpy_helpers import add_monkey, build, draw_panels, fresh_scene, state_of

    from adf_addon.blender import status, store

    fresh_scene()
    obj = add_monkey()
    target = 0.02  # Suzanne is ~2.7 units across: about 0.7% of its size
    assert build(error_mode="TARGET", error=target, max_level=7) == {"FINISHED"}
    header = _stats_ok(obj.data)
    stats = header["stats"]
    plan = stats["plan"]
    assert plan["model"] == "tradeoff_model" and plan["kind"] == stats["kind"] == "surface", plan
    assert stats["max_level"] == plan["max_level"] <= 7 and stats["threshold"] == plan["error"]
    # Recorded with the ADF itself, so it survives save/reload with the data.
    assert header["adf"]["info"]["plan"] == plan
    assert store.load_adf(obj.data).max_level == plan["max_level"]
    if plan["meets_target"]:
        assert stats["error"]["band"]["max"] <= target, (plan, stats["error"]["band"])
    calls = draw_panels()
    labels = [c[1] for c in calls if isinstance(c, tuple) and c[0] == "label"]
    for name in ("Target error", "Model picked", "Predicted error", "Predicted memory", "Max error near surface"):
        assert name in labels, (name, labels)
    assert state_of(obj).state == status.OK
    # A ceiling too low for the target: built anyway, the miss reported in the stats and the panel.
    assert build(error_mode="TARGET", error=1e-5, max_level=4) == {"FINISHED"}
    stats = store.read_header(obj.data)["stats"]
    assert stats["plan"]["meets_target"] is False and stats["max_level"] == 4
    assert any("out of reach" in w for w in stats["warnings"])
    labels = [c[1] for c in draw_panels() if isinstance(c, tuple) and c[0] == "label"]
    assert "Target out of reach: raise Max Level or the budget" in labels


def case_build_crack_free(tmp):
    """Crack-Free in the build settings: the stored field is continuous across levels; the panel says so."""
    from bpy_helpers import add_monkey, build, draw_panels, fresh_scene, state_of

    from adf_addon.blender import status, store
    from adf_addon.core.crack_free import face_jumps

    fresh_scene()
    obj = add_monkey()
    assert build(max_level=6) == {"FINISHED"}
    plain = face_jumps(store.load_adf(obj.data)).jump.max()
    assert build(max_level=6, crack_free=True) == {"FINISHED"}
    adf = store.load_adf(obj.data)
    stats = store.read_header(obj.data)["stats"]
    assert stats["crack_free"]["t_junctions"] > 0 and obj.data.adf_build.crack_free
    assert face_jumps(adf).jump.max() < 1e-3 * plain, (plain, face_jumps(adf).jump.max())
    assert state_of(obj).state == status.OK
    calls = draw_panels()
    assert ("prop", "crack_free") in calls
    assert "Crack-free" in [c[1] for c in calls if isinstance(c, tuple) and c[0] == "label"]
