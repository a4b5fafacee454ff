"""Build ADFs for View cases: the issue's five-Suzanne scene, the budget, shared meshes, bad input, status marks.

The scene: five Suzannes (separate meshes) on the camera axis at 3, 6, 12, 24
and 48 units (FOV 40 degrees, 960 x 540), one behind the camera and one
outside the frustum. Suzannes are scaled by ``SCALE`` so that the nearest
needs level 8 at 1 px (full-size Suzannes at 3 units fill the frame and
would need level 12: see docs/benchmarks/scene.md); the figures are the
issue's.
"""

import math

from case_marks import heavy

SCALE = 0.06
DISTANCES = (3.0, 6.0, 12.0, 24.0, 48.0)


def _print(*parts):
    print("VIEW", *parts, flush=True)


def _scene(axis_objects=True):
    """Camera at the origin looking down +Y; returns (camera, [suzannes near to far], behind, outside)."""
    import bpy
    from bpy_helpers import add_monkey, fresh_scene

    fresh_scene()
    data = bpy.data.cameras.new("view-camera")
    data.sensor_fit = "AUTO"
    data.angle = math.radians(40.0)
    data.clip_start, data.clip_end = 0.1, 200.0
    cam = bpy.data.objects.new("view-camera", data)
    bpy.context.scene.collection.objects.link(cam)
    cam.rotation_euler = (math.pi / 2, 0.0, 0.0)  # looks down +Y, Z up
    scene = bpy.context.scene
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 960, 540, 100
    suzannes = []
    for d in DISTANCES:
        obj = add_monkey()
        obj.name = obj.data.name = f"suzanne-{d:g}"
        obj.location = (0.0, d, 0.0)
        obj.rotation_euler = (0.0, 0.0, math.pi)  # facing the camera
        obj.scale = (SCALE,) * 3
        suzannes.append(obj)
    behind = add_monkey()
    behind.name = behind.data.name = "behind"
    behind.location, behind.scale = (0.0, -5.0, 0.0), (SCALE,) * 3
    outside = add_monkey()
    outside.name = outside.data.name = "outside"
    outside.location, outside.scale = (30.0, 5.0, 0.0), (SCALE,) * 3
    bpy.context.view_layer.update()
    return cam, suzannes, behind, outside


def _stats(obj):
    from adf_addon.blender import store

    header = store.read_header(obj.data)
    return None if header is None else header["stats"]


def _plan():
    import bpy

    from adf_addon.blender.view_ops import last_plan

    return last_plan(bpy.context.scene)


@heavy
def case_view_five_suzannes(tmp):
    """The one-level plan (Vary Across Objects off): separate objects, each at its own level, kept while they fit.
    The varying plan has its own case (case_view_varying_row)."""
    import bpy
    from bpy_helpers import build, select_only, snapshot

    from adf_addon.blender import store
    from adf_addon.blender.view_ops import stored_gpu_bytes

    cam, suzannes, behind, outside = _scene()
    # The two out of view already have ADFs: they must stay exactly as they are.
    select_only(behind, outside)
    assert build(max_level=4) == {"FINISHED"}
    before = {o.name: snapshot(o.data) for o in (behind, outside)}

    assert bpy.ops.object.adf_build_for_view(vary=False, pixel_error=1.0, gpu_budget_mb=0.0) == {"FINISHED"}
    plan = _plan()
    rows = {r["name"]: r for r in plan["rows"]}
    for obj in (behind, outside):
        assert not rows[obj.name]["built"] and snapshot(obj.data) == before[obj.name], rows[obj.name]
    assert rows["behind"]["skipped"] == "behind the camera"
    assert "field of view" in rows["outside"]["skipped"]

    levels = [_stats(o)["level_reached"] for o in suzannes]
    _print("levels near to far", levels)
    assert all(a >= b for a, b in zip(levels, levels[1:], strict=False)), levels
    assert levels[0] > levels[-1]
    gpu = [stored_gpu_bytes(o.data) for o in suzannes]
    # All five at the nearest one's level: five copies of the nearest (same mesh, same settings).
    ratio = sum(gpu) / (5 * gpu[0])
    _print("GPU bytes (stored layout)", gpu, f"ratio to 5x nearest {ratio:.3f}")
    # The figure, on the packs Build ADF stores by default (automatic: bricks, or grid where smaller) ...
    assert ratio <= 0.40, gpu
    # ... and on the hash packs too (the grid layout alone adds a fixed (2^6)^3 index of 2 MiB to every
    # ADF from level 6 up, whatever its size on screen: see scene.md).
    from adf_addon.gpu import pack

    adfs = [store.load_adf(o.data) for o in suzannes]
    for layout in ("hash", "hash_opt"):
        sizes = [pack(a, layout=layout).bytes["total"] for a in adfs]
        _print(f"GPU bytes ({layout})", sizes, f"ratio {sum(sizes) / (5 * sizes[0]):.3f}")
        assert sum(sizes) / (5 * sizes[0]) <= 0.40, (layout, sizes)
    resident = [_stats(o)["bytes_resident"] for o in suzannes]
    assert sum(resident) / (5 * resident[0]) <= 0.40, resident
    for obj in suzannes:
        view = _stats(obj)["view"]
        row = rows[obj.name]
        _print(obj.name, f"level {row['level']} predicted {row['predicted_pixel_error']:.3f} px measured "
                         f"{row['measured_pixel_error']:.3f} px, GPU {row['measured_gpu_bytes']} B "
                         f"(predicted {row['predicted_gpu_bytes']})")
        assert view["measured_pixel_error"] <= 1.5, (obj.name, view)
        assert row["measured_pixel_error"] == view["measured_pixel_error"]
        assert row["measured_gpu_bytes"] == stored_gpu_bytes(obj.data) > 0
        assert store.load_pack(obj.data) is not None

    # A second run changes nothing: every ADF is up to date.
    snap = {o.name: snapshot(o.data) for o in suzannes}
    assert bpy.ops.object.adf_build_for_view(vary=False, pixel_error=1.0, gpu_budget_mb=0.0) == {"FINISHED"}
    assert {o.name: snapshot(o.data) for o in suzannes} == snap

    # The camera moves a little: the ADFs still fit this view and are kept (no rebuild churn) ...
    cam.location = (0.0, 0.05, 0.0)
    bpy.context.view_layer.update()
    assert bpy.ops.object.adf_build_for_view(vary=False, pixel_error=1.0, gpu_budget_mb=0.0) == {"FINISHED"}
    assert {o.name: snapshot(o.data) for o in suzannes} == snap
    moved = {r["name"]: r for r in _plan()["rows"]}
    assert all(moved[o.name]["kept"] for o in suzannes), moved
    # ... unless asked to rebuild them for the exact view.
    assert bpy.ops.object.adf_build_for_view(vary=False, pixel_error=1.0, gpu_budget_mb=0.0,
                                             keep_fitting=False) == {"FINISHED"}
    assert not any(r.get("kept") for r in _plan()["rows"])
    # Much closer: the nearest needs more and is rebuilt finer, the far ones are kept. How close that is
    # depends on how far below 1 px the stored ADF measured (the threshold is a promise, so often well
    # below): step towards the nearest until its ADF no longer fits, short of its bounding box.
    for y in (1.5, 2.0, 2.3, 2.5, 2.6):
        cam.location = (0.0, y, 0.0)
        bpy.context.view_layer.update()
        assert bpy.ops.object.adf_build_for_view(vary=False, pixel_error=1.0, gpu_budget_mb=0.0) == {"FINISHED"}
        closer = {r["name"]: r for r in _plan()["rows"]}
        if not closer[suzannes[0].name].get("kept"):
            break
    _print("closer", [(n, r.get("level"), r.get("kept")) for n, r in closer.items()])
    assert not closer[suzannes[0].name]["kept"] and _stats(suzannes[0])["max_level"] > levels[0]
    assert closer[suzannes[-1].name]["kept"]
    assert all(closer[o.name]["measured_pixel_error"] <= 1.5 for o in suzannes if closer[o.name]["built"])
    cam.location = (0.0, 0.0, 0.0)
    bpy.context.view_layer.update()

    # Half of the unconstrained plan's predicted GPU bytes: the plan fits and says what it relaxed.
    half = plan["predicted_gpu_bytes"] / 2 / 2**20
    assert bpy.ops.object.adf_build_for_view(vary=False, pixel_error=1.0, gpu_budget_mb=half) == {"FINISHED"}
    relaxed = _plan()
    _print("budget", f"{half:.2f} MiB", "relaxed", relaxed["relaxed"], "fits", relaxed["fits"])
    assert relaxed["fits"] and relaxed["predicted_gpu_bytes"] <= half * 2**20
    assert relaxed["relaxed"] and all(px > 1.0 for px in relaxed["relaxed"].values())
    for row in relaxed["rows"]:
        if row.get("relaxed"):
            assert row["predicted_pixel_error"] == relaxed["relaxed"][row["key"]]
    assert sum(stored_gpu_bytes(o.data) for o in suzannes) <= sum(gpu)

    # A Max Level too shallow for the nearest: built at the ceiling, and the plan says it misses the pixel error.
    assert bpy.ops.object.adf_build_for_view(vary=False, pixel_error=1.0, gpu_budget_mb=0.0,
                                             max_level=5) == {"FINISHED"}
    row = {r["name"]: r for r in _plan()["rows"]}[suzannes[0].name]
    assert row["level"] == 5 and row["meets_target"] is False and row["predicted_pixel_error"] > 1.0, row
    assert _stats(suzannes[0])["max_level"] == 5


def case_view_shared_meshes_and_instances(tmp):
    """Linked duplicates and collection instances share one ADF, built for the most demanding placement."""
    import bpy

    cam, suzannes, behind, outside = _scene()
    for obj in (behind, outside, *suzannes[1:]):
        bpy.data.objects.remove(obj)
    near = suzannes[0]
    near.location = (0.0, 24.0, 0.0)
    twin = near.copy()  # a linked duplicate (same mesh), much nearer
    twin.location = (0.4, 6.0, 0.0)
    bpy.context.scene.collection.objects.link(twin)
    bpy.context.view_layer.update()
    assert bpy.ops.object.adf_build_for_view(pixel_error=1.0) == {"FINISHED"}
    rows = {r["name"]: r for r in _plan()["rows"]}
    assert rows[near.name]["level"] == rows[twin.name]["level"]
    assert rows[near.name]["shared_with"] == [twin.name]
    level_shared = _stats(near)["level_reached"]
    rows_shared_level = rows[near.name]["level"]

    # Alone at 24 units the mesh needs less.
    bpy.data.objects.remove(twin)
    assert bpy.ops.object.adf_build_for_view(pixel_error=1.0) == {"FINISHED"}
    level_alone = _stats(near)["level_reached"]
    _print("shared level", level_shared, "alone", level_alone)
    assert level_alone < level_shared

    # A collection instance of a hidden-away collection, placed near the camera: the instance drives the level.
    coll = bpy.data.collections.new("props")
    bpy.context.scene.collection.children.link(coll)
    bpy.context.scene.collection.objects.unlink(near)
    coll.objects.link(near)
    bpy.context.view_layer.layer_collection.children["props"].exclude = True
    empty = bpy.data.objects.new("props-instance", None)
    empty.instance_type, empty.instance_collection = "COLLECTION", coll
    empty.location = (0.4, -18.0, 0.0)  # the instance: near + (0.4, -18, 0) = (0.4, 6, 0)
    bpy.context.scene.collection.objects.link(empty)
    bpy.context.view_layer.update()
    # Keep Fitting off: the level-5 ADF built alone may measure within the pixel error from the instance's
    # place too (sheet leaves made Suzanne's level-5 field closer: 0.97 px), and would then rightly be kept.
    assert bpy.ops.object.adf_build_for_view(pixel_error=1.0, keep_fitting=False) == {"FINISHED"}
    rows = _plan()["rows"]
    _print("instance rows", [(r["name"], r.get("level"), r["built"]) for r in rows])
    assert [r["name"] for r in rows] == [f"{near.name} (instanced by props-instance)"]
    assert rows[0]["level"] == rows_shared_level
    assert _stats(near)["level_reached"] == level_shared


def case_view_bad_input(tmp):
    import bpy
    from bpy_helpers import data_counts, expect_error, snapshot

    cam, suzannes, behind, outside = _scene()
    for obj in suzannes[2:]:
        bpy.data.objects.remove(obj)
    suzannes = suzannes[:2]
    bpy.data.objects.remove(outside)
    everything = {m.name: snapshot(m) for m in bpy.data.meshes}
    counts = data_counts()

    def unchanged():
        assert {m.name: snapshot(m) for m in bpy.data.meshes} == everything
        assert data_counts() == counts

    # Zero and negative pixel errors: a clear error, nothing built.
    for value in (0.0, -1.0):
        expect_error(lambda v=value: bpy.ops.object.adf_build_for_view(pixel_error=v), "Pixel Error must be positive")
        unchanged()
    # No camera.
    bpy.context.scene.camera = None
    expect_error(lambda: bpy.ops.object.adf_build_for_view(), "no camera", "nothing was built")
    unchanged()
    bpy.context.scene.camera = cam
    # From Viewport without a viewport (background mode).
    expect_error(lambda: bpy.ops.object.adf_build_for_view(use_viewport=True), "3D viewport")
    unchanged()

    # An object with zero scale: skipped and reported, the rest built.
    suzannes[1].scale = (0.0, SCALE, SCALE)
    bpy.context.view_layer.update()
    assert bpy.ops.object.adf_build_for_view(max_level=7) == {"FINISHED"}
    rows = {r["name"]: r for r in _plan()["rows"]}
    assert not rows[suzannes[1].name]["built"] and "zero scale" in rows[suzannes[1].name]["skipped"]
    assert snapshot(suzannes[1].data) == everything[suzannes[1].data.name]
    assert _stats(suzannes[0]) is not None
    suzannes[1].scale = (SCALE,) * 3

    # The camera inside an object: that one is skipped (the tracer starts outside surfaces), the others built.
    bpy.ops.mesh.primitive_cube_add(size=2.0, location=(0.0, 0.0, 0.0))
    box = bpy.context.active_object
    box.name = box.data.name = "room"
    bpy.context.view_layer.update()
    assert bpy.ops.object.adf_build_for_view(max_level=7) == {"FINISHED"}
    rows = {r["name"]: r for r in _plan()["rows"]}
    assert rows["room"]["skipped"] == "the camera is inside it" and _stats(box) is None
    assert rows[suzannes[1].name]["built"]
    bpy.data.objects.remove(box)

    # Orthographic camera: planned with its constant pixels per unit, so equal objects get equal levels.
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 2.0
    suzannes[1].location = (0.1, 12.0, 0.0)
    bpy.context.view_layer.update()
    assert bpy.ops.object.adf_build_for_view(max_level=9) == {"FINISHED"}
    rows = {r["name"]: r for r in _plan()["rows"]}
    _print("ortho rows", [(n, r.get("level")) for n, r in rows.items()])
    assert rows[suzannes[0].name]["level"] == rows[suzannes[1].name]["level"]
    assert rows["behind"]["skipped"] == "behind the camera"
    # Panoramic cameras: refused.
    cam.data.type = "PANO"
    expect_error(lambda: bpy.ops.object.adf_build_for_view(), "panoramic")


def case_view_status_marks(tmp):
    """After the camera moves closer a one-level ADF is coarser than the view needs; farther, finer."""
    import bpy
    from bpy_helpers import draw_panels, select_only, state_of

    from adf_addon.blender import status

    cam, suzannes, behind, outside = _scene()
    obj = suzannes[1]  # 6 units
    for other in (*suzannes[:1], *suzannes[2:], behind, outside):
        bpy.data.objects.remove(other)
    assert bpy.ops.object.adf_build_for_view(vary=False, pixel_error=1.0) == {"FINISHED"}
    select_only(obj)
    header = state_of(obj).header
    marks = {}
    for name, ys in (("same", (0.0,)), ("closer", (4.0, 4.8, 5.1, 5.3, 5.5)), ("farther", (-12.0,))):
        for y in ys:  # closer: step towards it until the stored ADF's measured error no longer fits
            cam.location = (0.0, y, 0.0)
            bpy.context.view_layer.update()
            marks[name] = status.view_mark(obj, bpy.context, header)
            _print(name, y, marks[name])
            if marks[name][0] != "CHECKMARK":
                break
        if name == "closer":
            y_closer = y
    assert marks["same"][0] == "CHECKMARK"
    assert marks["closer"][0] == "ERROR" and "Coarser than this view needs" in marks["closer"][1]
    assert marks["farther"][0] == "INFO" and "Finer than this view needs" in marks["farther"][1]
    cam.location = (0.0, 30.0, 0.0)
    bpy.context.view_layer.update()
    assert "Not seen" in status.view_mark(obj, bpy.context, header)[1]
    # The panels draw the mark, the view stats and the plan without raising (at the "closer" camera).
    cam.location = (0.0, y_closer, 0.0)
    bpy.context.view_layer.update()
    calls = draw_panels()
    labels = [c[1] for c in calls if isinstance(c, tuple) and c[0] == "label"]
    assert ("operator", "object.adf_build_for_view") in calls
    assert any("Coarser than this view needs" in t for t in labels), labels
    assert "Built for view" in labels and any("px measured" in t for t in labels), labels
    assert any(t.startswith(f"{obj.name}: level ") for t in labels), labels  # the plan's row
    assert any("predicted" in t and "measured" in t and "GPU" in t for t in labels), labels


def _fake_view_operator(**props):
    """The operator's own planning/modal/finish code on a stand-in instance (background mode has no window)."""
    from types import SimpleNamespace

    import bpy
    from cases_build import MODAL_METHODS, _FakeWindowManager, _FakeWorkspace, stand_in

    from adf_addon.blender.view_ops import OBJECT_OT_adf_build_for_view as Op

    op = stand_in(Op, MODAL_METHODS + ("_built", "_planned", "_tasks_for", "_inputs", "_plan", "_budget",
                                       "_write_plan", "_task", "_add_task", "_up_to_date", "_start_build",
                                       "_begin_modal", "_progressive", "_running_text"))
    values = {"pixel_error": 1.0, "gpu_budget_mb": 0.0, "max_level": 10, "kind": "BOUNDARY", "use_viewport": False,
              "keep_fitting": True, "vary": True}
    values.update(props)
    for k, v in values.items():
        setattr(op, k, v)
    op.properties = SimpleNamespace(is_property_set=lambda name: name in props)
    op._timer = "timer"  # as _begin_modal leaves it in a real run
    c = bpy.context
    context = SimpleNamespace(window_manager=_FakeWindowManager(), workspace=_FakeWorkspace(), scene=c.scene,
                              preferences=c.preferences, view_layer=c.view_layer,
                              evaluated_depsgraph_get=c.evaluated_depsgraph_get)
    return op, context


def case_view_modal_plan_then_build(tmp):
    """Interactive runs plan in a thread (Esc cancels), then build with Build ADF's modal loop."""
    import bpy
    from bpy_helpers import data_counts, snapshot
    from cases_build import _drive, _event

    from adf_addon.blender import view_ops
    from adf_addon.blender.job import CallJob

    cam, suzannes, behind, outside = _scene()
    for obj in suzannes[2:]:
        bpy.data.objects.remove(obj)

    def start(op, context):
        inputs = op._inputs(context)
        op._inputs_taken = inputs
        op._planner = CallJob(lambda progress: op._plan(inputs, progress))
        op._planner.start()

    # Esc while planning (fresh probes): nothing changes.
    view_ops._PROBES.clear()
    before = {m.name: snapshot(m) for m in bpy.data.meshes}
    counts = data_counts()
    op, context = _fake_view_operator()
    start(op, context)
    assert op.modal(context, _event("MOUSEMOVE")) == {"PASS_THROUGH"}
    assert _drive(op, context, first=_event("ESC", "PRESS")) == {"CANCELLED"}
    assert {m.name: snapshot(m) for m in bpy.data.meshes} == before and data_counts() == counts
    assert any("cancelled" in msg for _, msg in op.reports), op.reports
    assert context.window_manager.timers_removed == 1 and context.workspace.texts[-1] is None

    # A full run: plan in the thread, then the build worker, then the write on the main thread.
    op, context = _fake_view_operator()
    start(op, context)
    assert _drive(op, context) == {"FINISHED"}
    assert all(_stats(o)["view"]["measured_pixel_error"] <= 1.5 for o in suzannes[:2])
    assert _stats(behind) is None and _plan()["rows"][0]["built"]
    assert context.window_manager.timers_removed == 1 and context.window_manager.ended == 1
    assert any("Built ADF" in msg for _, msg in op.reports), op.reports

    # A planning failure (an unmodelled kind reaching the core) is reported, nothing is written.
    before = {m.name: snapshot(m) for m in bpy.data.meshes}
    op, context = _fake_view_operator(kind="GLOBAL")
    start(op, context)
    assert _drive(op, context) == {"CANCELLED"}
    assert any(kind == "ERROR" and "trade-off model" in msg for kind, msg in op.reports), op.reports
    assert {m.name: snapshot(m) for m in bpy.data.meshes} == before


def case_view_camera_matches_blender(tmp):
    """The planner's camera projects world points where Blender's own camera does (sensor fit, shift, resolution
    percentage, clip range, orthographic)."""
    import bpy
    import numpy as np
    from bpy_extras.object_utils import world_to_camera_view
    from mathutils import Vector

    from adf_addon.blender.cameras import scene_camera

    cam, *_ = _scene()
    scene = bpy.context.scene
    rng = np.random.default_rng(3)
    for setup in ({"sensor_fit": "AUTO"}, {"sensor_fit": "VERTICAL", "shift_x": 0.1, "lens": 35.0},
                  {"sensor_fit": "HORIZONTAL", "shift_y": -0.05, "percentage": 50},
                  {"type": "ORTHO", "ortho_scale": 7.0}):
        pct = setup.pop("percentage", 100)
        scene.render.resolution_percentage = pct
        for k, v in setup.items():
            setattr(cam.data, k, v)
        cam.location, cam.rotation_euler = (0.3, -1.0, 0.2), (math.pi / 2 - 0.1, 0.0, 0.2)
        bpy.context.view_layer.update()
        vc = scene_camera(scene, bpy.context.evaluated_depsgraph_get())
        assert (vc.width, vc.height) == (960 * pct // 100, 540 * pct // 100)
        pts = rng.uniform((-4, 2, -3), (4, 20, 3), size=(200, 3))
        theirs = np.array([world_to_camera_view(scene, cam, Vector(p))[:] for p in pts])
        mine = vc.pixels(pts)
        front = vc.eye_space(pts)[:, 2] < 0
        expected = np.stack([theirs[:, 0] * vc.width, (1.0 - theirs[:, 1]) * vc.height], axis=1)
        np.testing.assert_allclose(mine[front], expected[front], atol=1e-3, err_msg=str(setup))
        near, far = cam.data.clip_start, cam.data.clip_end
        inside = (theirs[:, 0] >= 0) & (theirs[:, 0] <= 1) & (theirs[:, 1] >= 0) & (theirs[:, 1] <= 1) \
            & (theirs[:, 2] >= near) & (theirs[:, 2] <= far)
        assert (vc.in_view(pts) == inside).mean() > 0.99, setup
        _print("camera", setup, f"{pct}%", "in view", int(inside.sum()), "of", len(pts))


def _row_scene(copies=12, size=(200, 112)):
    """One mesh object of ``copies`` Suzannes in a row (an Array modifier) receding from the scene camera."""
    import bpy
    from bpy_helpers import add_monkey, fresh_scene

    fresh_scene()
    data = bpy.data.cameras.new("row-camera")
    data.sensor_fit, data.angle = "AUTO", math.radians(40.0)
    data.clip_start, data.clip_end = 0.05, 200.0
    cam = bpy.data.objects.new("row-camera", data)
    bpy.context.scene.collection.objects.link(cam)
    scene = bpy.context.scene
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = *size, 100
    obj = add_monkey()
    obj.name = obj.data.name = "row"
    obj.rotation_euler = (0.0, 0.0, math.pi)  # facing the camera (-Y)
    obj.scale = (0.2,) * 3
    array = obj.modifiers.new("row", "ARRAY")
    array.count, array.use_relative_offset, array.use_constant_offset = copies, False, True
    array.constant_offset_displace = (0.0, -5.0, 0.0)  # local -Y is world +Y (turned): 1 unit apart
    _aim(cam, (0.45, -1.5, 0.25), (-0.3, 5.5, 0.0))
    return cam, obj


def _aim(cam, eye, target):
    import bpy
    from mathutils import Vector

    cam.location = eye
    cam.rotation_euler = (Vector(target) - Vector(eye)).to_track_quat("-Z", "Y").to_euler()
    bpy.context.view_layer.update()


def case_view_varying_row(tmp):
    """Build for View varies the level across one object (12 Suzannes in a row), and a new view refines it."""
    import bpy
    import numpy as np
    from bpy_helpers import select_only, snapshot, state_of

    from adf_addon.blender import status, store
    from adf_addon.blender.view_ops import stored_gpu_bytes

    cam, obj = _row_scene()
    kw = {"pixel_error": 1.0, "gpu_budget_mb": 0.0, "max_level": 9}
    assert bpy.ops.object.adf_build_for_view(vary=False, **kw) == {"FINISHED"}
    one = store.load_adf(obj.data)
    one_bytes, one_gpu = one.bytes_stored()["total"], stored_gpu_bytes(obj.data)
    assert one.ceiling is None

    assert bpy.ops.object.adf_build_for_view(**kw) == {"FINISHED"}  # Vary Across Objects is the default
    adf = store.load_adf(obj.data)
    view = _stats(obj)["view"]
    row = _plan()["rows"][0]
    _print("varying", row["ceiling"], "bytes", adf.bytes_stored()["total"], "of", one_bytes, "GPU",
           stored_gpu_bytes(obj.data), "of", one_gpu, "px", view["measured_pixel_error"])
    assert adf.ceiling is not None and adf.ceiling.max_level == adf.max_level == row["level"]
    assert row["ceiling"]["min_level"] < row["ceiling"]["max_level"] and view["varying"] == row["ceiling"]
    assert adf.bytes_stored()["total"] < 0.6 * one_bytes and stored_gpu_bytes(obj.data) < one_gpu
    # The error measured point by point from the camera, not the band maximum times the nearest demand.
    assert view["measured_pixel_error"] == row["measured_pixel_error"] > 0
    assert adf.info["projected_error"]["points"] > 1000
    select_only(obj)
    assert status.view_mark(obj, bpy.context, state_of(obj).header)[0] == "CHECKMARK"

    # The same view again: up to date, nothing written.
    snap = snapshot(obj.data)
    assert bpy.ops.object.adf_build_for_view(**kw) == {"FINISHED"}
    assert snapshot(obj.data) == snap

    # The camera turns towards the nearest copy: refined (the stored threshold serves this view), not rebuilt.
    _aim(cam, (0.45, -1.5, 0.25), (-0.9, 5.5, 0.0))
    mark = status.view_mark(obj, bpy.context, state_of(obj).header)
    assert mark[0] == "INFO" and "another view" in mark[1], mark
    assert bpy.ops.object.adf_build_for_view(**kw) == {"FINISHED"}
    row = _plan()["rows"][0]
    refined = store.load_adf(obj.data)
    _print("turned", row.get("refined"), row["ceiling"], refined.info.get("rebuild"))
    assert row["refined"] and refined.info["rebuild"]["incremental"]
    assert refined.info["rebuild"]["resampled_queries"] < 0.5 * adf.info["exact_queries"]
    assert not np.array_equal(refined.ceiling.levels, adf.ceiling.levels)
    # What a fresh build for this view gives, bit for bit.
    from adf_addon.blender.geometry import evaluated_triangles
    from adf_addon.core import Mesh
    from adf_addon.core import build as core_build
    from adf_addon.core.params import BuildParams

    vertices, triangles = evaluated_triangles(obj, bpy.context.evaluated_depsgraph_get())
    fresh = core_build(Mesh.from_arrays(vertices.astype(np.float64), triangles), BuildParams(**refined.params),
                       ceiling=refined.ceiling)
    assert np.array_equal(fresh.leaf_level, refined.leaf_level)
    assert np.array_equal(fresh.sample_value, refined.sample_value)
    assert status.view_mark(obj, bpy.context, state_of(obj).header)[0] == "CHECKMARK"

    # Another setting changed since (the memory budget): the same view builds again, it does not refine
    # with the old settings.
    from adf_addon.blender.prefs import get_prefs

    owner = obj.data.adf_build if obj.data.adf_build.use_mesh_settings else get_prefs(bpy.context)
    owner.max_memory_mb = 3000.0
    assert bpy.ops.object.adf_build_for_view(**kw) == {"FINISHED"}
    rebuilt = store.load_adf(obj.data)
    assert not _plan()["rows"][0]["refined"] and rebuilt.info.get("rebuild") is None
    assert rebuilt.params["max_memory_mb"] == 3000.0 and rebuilt.ceiling == refined.ceiling
    assert np.array_equal(rebuilt.leaf_level, refined.leaf_level)  # the budget never bound: the same octree
    refined = rebuilt

    # Saved and reopened: the ceiling is kept with the ADF.
    path = tmp / "row.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    back = store.load_adf(bpy.data.meshes["row"])
    assert back.ceiling == refined.ceiling and np.array_equal(back.leaf_level, refined.leaf_level)
