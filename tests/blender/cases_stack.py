"""The ADF operation stack in Blender: live in the overlay, renamed and deleted operands, bad input, Apply.

Each case prints its measurements (``STACK ...`` lines).
"""

from case_marks import draws

SIZE = (256, 256)
EYE = (4.5, -6.0, 3.5)
LEVEL = 6


def _print(*parts):
    print("STACK", *parts, flush=True)


def _scene():
    """A UV sphere and a torus beside it, both built at LEVEL; the sphere active, its ADF shown alone."""
    import bpy
    from bpy_helpers import fresh_scene, select_only
    from overlay_scene import add_camera

    from adf_addon.shading.blender_info import init_gpu_background

    init_gpu_background()
    fresh_scene()
    bpy.ops.mesh.primitive_torus_add(location=(0.9, 0.0, 0.2), major_radius=0.9, minor_radius=0.3)
    torus = bpy.context.active_object
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0, segments=48, ring_count=24)
    sphere = bpy.context.active_object
    for obj in (torus, sphere):
        select_only(obj)
        assert bpy.ops.object.adf_build(max_level=LEVEL) == {"FINISHED"}
    select_only(sphere)
    sphere.adf_display.show, sphere.adf_display.mode = True, "ALONE"
    torus.adf_display.show = False
    return sphere, torus, add_camera(EYE)


def _drawn(obj, cam):
    from overlay_scene import overlay

    return overlay([obj], cam, SIZE).drawn


@draws
def case_stack_live_then_apply(tmp):
    """A smooth union drawn live; moving the operand or animating the blend redraws without an upload; renaming
    the operand, saving and reopening keep the stack; Apply bakes the same picture as one undo step (undo and
    redo), marks the ADF baked, and Build ADF then leaves it."""
    import bpy
    import numpy as np
    from bpy_helpers import expect_error, state_of

    from adf_addon.blender import status, store
    from adf_addon.blender.overlay import reference
    from adf_addon.blender.overlay.cache import COUNTERS
    from adf_addon.blender.stack import overlay as stack_overlay

    sphere, torus, cam = _scene()
    plain = _drawn(sphere, cam)
    assert bpy.ops.object.adf_stack_add(operation="UNION") == {"FINISHED"}
    step = sphere.adf_stack.steps[0]
    step.operand, step.blend = torus, 0.2
    live = _drawn(sphere, cam)
    assert live.sum() > plain.sum() * 1.2, (live.sum(), plain.sum())  # the torus joined the sphere
    assert stack_overlay.problems(sphere) == []
    uploads = COUNTERS["uploads"]
    torus.location.x = -0.9
    bpy.context.view_layer.update()
    moved = _drawn(sphere, cam)
    assert COUNTERS["uploads"] == uploads  # a move is a matrix: no upload, no rebuild
    assert reference.iou(live, moved) < 0.95
    torus.location.x = 0.9
    bpy.context.view_layer.update()
    again = _drawn(sphere, cam)
    assert reference.iou(live, again) > 0.999
    # Toggle, reorder, remove: like modifiers, each redrawn at once.
    step.enabled = False
    assert reference.iou(plain, _drawn(sphere, cam)) > 0.999
    step.enabled = True
    assert bpy.ops.object.adf_stack_add(operation="OFFSET") == {"FINISHED"}
    steps = sphere.adf_stack.steps
    steps[1].distance = 0.1
    grown = _drawn(sphere, cam)
    assert grown.sum() > live.sum()
    assert bpy.ops.object.adf_stack_move(direction="UP") == {"FINISHED"}
    assert [s.operation for s in steps] == ["OFFSET", "UNION"] and sphere.adf_stack.active == 0
    assert bpy.ops.object.adf_stack_remove() == {"FINISHED"}
    assert [s.operation for s in steps] == ["UNION"]
    step = steps[0]
    assert reference.iou(live, _drawn(sphere, cam)) > 0.999
    # Renaming the operand keeps the step (an object pointer).
    torus.name = "Ring"
    assert reference.iou(live, _drawn(sphere, cam)) > 0.999
    # A keyframed number: each frame draws its own value, with no upload.
    step.keyframe_insert("blend", frame=1)
    step.blend = 0.6
    step.keyframe_insert("blend", frame=10)
    bpy.context.scene.frame_set(10)
    wider = _drawn(sphere, cam)
    bpy.context.scene.frame_set(1)
    assert abs(step.blend - 0.2) < 1e-6 and reference.iou(live, _drawn(sphere, cam)) > 0.999
    assert not np.array_equal(wider, live) and COUNTERS["uploads"] == uploads
    sphere.animation_data_clear()
    step = sphere.adf_stack.steps[0]
    step.blend = 0.2
    # Save and reopen: the stack, its operand and the picture come back.
    path = tmp / "stack.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    sphere, cam = bpy.data.objects["Sphere"], bpy.data.objects["overlay-camera"]
    step = sphere.adf_stack.steps[0]
    assert step.operation == "UNION" and step.operand.name == "Ring" and abs(step.blend - 0.2) < 1e-6
    bpy.context.view_layer.objects.active = sphere
    assert reference.iou(live, _drawn(sphere, cam)) > 0.999
    # Apply: the bake of what is drawn.
    before = store.read_header(sphere.data)
    bpy.ops.ed.undo_push(message="before Apply Stack")
    assert bpy.ops.object.adf_stack_apply() == {"FINISHED"}
    bpy.ops.ed.undo_push(message="Apply Stack")  # as the operator's UNDO flag does with a window
    header = store.read_header(sphere.data)
    assert store.is_baked(header) and header["source_hash"] != before["source_hash"]
    assert len(sphere.adf_stack.steps) == 0
    # Undo brings back the object's own ADF and its step; redo the bake.
    assert bpy.ops.ed.undo() == {"FINISHED"}
    sphere = bpy.data.objects["Sphere"]
    assert store.read_header(sphere.data)["source_hash"] == before["source_hash"]
    assert len(sphere.adf_stack.steps) == 1 and sphere.adf_stack.steps[0].operand.name == "Ring"
    assert bpy.ops.ed.redo() == {"FINISHED"}
    sphere, cam = bpy.data.objects["Sphere"], bpy.data.objects["overlay-camera"]
    assert store.is_baked(store.read_header(sphere.data)) and len(sphere.adf_stack.steps) == 0
    bpy.context.view_layer.objects.active = sphere
    baked = _drawn(sphere, cam)
    score = reference.iou(live, baked)
    _print(f"live vs baked, level {LEVEL}: IoU {score:.4f} ({int(live.sum())} px)")
    assert score >= 0.99, score
    assert state_of(sphere).state == status.BAKED
    # The baked ADF survives a save and a reopen, still marked and drawn the same.
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    sphere, cam = bpy.data.objects["Sphere"], bpy.data.objects["overlay-camera"]
    assert store.is_baked(store.read_header(sphere.data)) and len(sphere.adf_stack.steps) == 0
    assert reference.iou(baked, _drawn(sphere, cam)) > 0.999
    from bpy_helpers import select_only

    select_only(sphere)
    expect_error(lambda: bpy.ops.object.adf_build(max_level=LEVEL), "baked from its operation stack")
    assert store.is_baked(store.read_header(sphere.data))  # Build did not overwrite it
    np.save(tmp / "live.npy", live)


@draws
def case_stack_bad_input_changes_nothing(tmp):
    """Missing, self and ADF-less operands, bad numbers: a clear error on Apply, a named problem in the panel, the
    rest of the stack still drawn, and the stored ADF and the steps unchanged."""
    import bpy
    from bpy_helpers import draw_panels, expect_error, snapshot

    from adf_addon.blender import store
    from adf_addon.blender.overlay import reference
    from adf_addon.blender.stack import overlay as stack_overlay

    sphere, torus, cam = _scene()
    plain = _drawn(sphere, cam)
    kept = snapshot(sphere.data)
    steps = sphere.adf_stack.steps

    def apply_fails(*fragments):
        expect_error(lambda: bpy.ops.object.adf_stack_apply(), *fragments)
        assert snapshot(sphere.data) == kept and not store.is_baked(store.read_header(sphere.data))

    bpy.ops.object.adf_stack_add(operation="UNION")
    apply_fails("step 1", "no operand")
    steps[0].operand = sphere
    apply_fails("step 1", "is the object itself")
    bpy.ops.mesh.primitive_cube_add(location=(3.0, 0.0, 0.0))
    cube = bpy.context.active_object
    bpy.context.view_layer.objects.active = sphere
    steps[0].operand = cube
    apply_fails("step 1", "has no ADF")
    steps[0].operand, steps[0].blend = torus, 50.0
    apply_fails("step 1", "blend radius")
    steps[0].blend = 0.1
    bpy.ops.object.adf_stack_add(operation="SHELL")
    steps[1].thickness = 0.0
    apply_fails("step 2", "thickness must be positive")
    bpy.ops.object.adf_stack_add(operation="MORPH")
    steps[1].thickness, steps[2].operand, steps[2].t = 0.05, torus, 1.5
    apply_fails("step 3", "within [0, 1]")
    assert len(steps) == 3
    # Live, the bad step is left out and named; the good ones still draw.
    drawn = _drawn(sphere, cam)
    problems = stack_overlay.problems(sphere)
    assert len(problems) == 1 and "step 3" in problems[0], problems
    assert drawn.sum() > 0 and reference.iou(drawn, plain) < 0.99
    draw_panels()  # the stack panel draws (its problem row too) without raising
    # A linked duplicate of the sphere: its own (empty) stack draws the shared ADF as it is; Apply refuses, as
    # Blender's modifiers do on multi-user data; as an operand it is another placement of the same ADF.
    bpy.ops.object.select_all(action="DESELECT")
    sphere.select_set(True)
    bpy.context.view_layer.objects.active = sphere
    bpy.ops.object.duplicate(linked=True)
    twin = bpy.context.active_object
    twin.location.x = 4.0
    twin.adf_stack.steps.clear()
    bpy.context.view_layer.update()
    assert twin.data == sphere.data and len(sphere.adf_stack.steps) == 3
    bpy.context.view_layer.objects.active = sphere
    apply_fails("shares its mesh")
    bpy.ops.object.adf_stack_add(operation="UNION")
    steps[3].operand = twin
    assert len([p for p in (stack_overlay.problems(sphere) if _drawn(sphere, cam).any() else ["nothing"])
                if "step 4" in p]) == 0
    sphere.adf_stack.active = 3
    bpy.ops.object.adf_stack_remove()
    bpy.data.objects.remove(twin)
    # A deleted operand: the steps that need it are named, the object still draws.
    bpy.data.objects.remove(torus)
    drawn = _drawn(sphere, cam)
    problems = stack_overlay.problems(sphere)
    assert any("no operand" in p for p in problems), problems
    assert reference.iou(drawn, plain) > 0.97  # the shell of the sphere alone, seen from outside: the sphere
    apply_fails("no operand")
    _print(f"problems after deleting the operand: {problems}")
