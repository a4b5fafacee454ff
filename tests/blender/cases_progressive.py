"""Progressive Build ADF through the operator: a coarse level drawn at once, the full ADF stored at the end.

Background mode draws nothing by itself, so ``operators.landed_hooks`` draws
each landed level into an offscreen (the same overlay draw the viewport
uses), the way the modal build shows it in the viewport. Prints
``PROGRESSIVE ...`` lines with the time from the operator call to the first
drawn level (``python tests/blender/run_case.py progressive_build``).
"""

from case_marks import draws, heavy

SIZE = (128, 128)


def _print(*parts):
    print("PROGRESSIVE", *parts, flush=True)


@draws
@heavy
def case_progressive_build(tmp):
    """Suzanne and the bunny at level 8 (on today's Blender, 5.3 on Vulkan; Suzanne alone on the other runs: the
    builds are the core's, the same everywhere, and took most of the suite's time; Spot, between the two in size,
    added 15 s of Vulkan draws and nothing the two do not cover): level 4 drawn first (time printed), then 6, then
    8 stored; the result is the plain build's (its time printed too); a cancel at level 6
    keeps the previous ADF and draws it again."""
    import os
    import time

    import bpy
    import numpy as np
    from bpy_helpers import add_shared_mesh, fresh_scene, select_only, snapshot
    from overlay_scene import add_camera, overlay

    from adf_addon.blender import operators, store
    from adf_addon.blender.job import BuildCancelled
    from adf_addon.blender.overlay.cache import CACHE
    from adf_addon.shading.blender_info import init_gpu_background

    init_gpu_background()
    fresh_scene()
    cam = add_camera((2.6, -5.6, 2.0))
    today = bpy.app.version[:2] >= (5, 3) and os.environ.get("VK_ICD_FILENAMES") != "/none"
    for filename in ("suzanne.obj", "stanford-bunny.obj") if today else ("suzanne.obj",):
        obj = add_shared_mesh(filename)
        lo, hi = np.array(obj.bound_box).min(axis=0), np.array(obj.bound_box).max(axis=0)
        from overlay_scene import aim

        aim(cam, tuple((lo + hi) / 2 + np.array([0.0, -3.0, 1.0]) * float((hi - lo).max())), tuple((lo + hi) / 2))
        select_only(obj)
        obj.adf_display.show = True
        drawn, clock = [], {}

        def hook(context, landed, obj=obj, drawn=drawn, clock=clock):
            t_hook = time.perf_counter()
            assert store.read_header(obj.data) is None, "a landed level must not be stored"
            assert operators.show_landed(context, landed)
            frame = overlay([obj], cam, SIZE)
            drawn.append((landed.level, t_hook - clock["t0"], int(frame.drawn.sum())))
            # The offscreen draw runs inside the build here (background mode); in the viewport the main thread
            # draws while the worker goes on. Its time is counted apart.
            clock["hooks"] = clock.get("hooks", 0.0) + time.perf_counter() - t_hook

        operators.landed_hooks.append(hook)
        try:
            clock["t0"] = time.perf_counter()
            assert bpy.ops.object.adf_build(max_level=8, progressive=True) == {"FINISHED"}
            total = time.perf_counter() - clock["t0"]
        finally:
            operators.landed_hooks.remove(hook)
        assert [d[0] for d in drawn] == [4, 6, 8], drawn
        assert all(px > 100 for _, _, px in drawn), drawn
        assert not CACHE.previews(), "previews must end with the build"
        stored = store.load_adf(obj.data)
        header = store.read_header(obj.data)
        assert stored.max_level == 8 and header["stats"]["max_level"] == 8
        final = overlay([obj], cam, SIZE)
        assert final.drawn.sum() == drawn[-1][2]  # the stored ADF draws what the last landed level drew
        _print(f"{obj.name}: level 4 drawn {drawn[0][1]:.3f} s after Build ADF, level 6 at {drawn[1][1]:.2f} s, "
               f"level 8 at {drawn[2][1]:.2f} s; the operator returned after {total:.2f} s")
        # The same settings without progressive: the same stored ADF.
        samples = stored.sample_value.copy()
        del obj.data[store.KEY]
        t0 = time.perf_counter()
        assert bpy.ops.object.adf_build(max_level=8) == {"FINISHED"}
        plain = time.perf_counter() - t0
        assert np.array_equal(store.load_adf(obj.data).sample_value, samples)
        _print(f"{obj.name}: plain Build ADF {plain:.2f} s; progressive / plain {total / plain:.2f}, "
               f"{(total - clock['hooks']) / plain:.2f} without the test's offscreen draws ({clock['hooks']:.2f} s)")

    # Cancelled at level 6: nothing changed, the previous ADF is drawn again.
    before = snapshot(obj.data)
    previous = overlay([obj], cam, SIZE).drawn.sum()

    def cancel(context, landed):
        operators.show_landed(context, landed)
        if landed.level == 6:
            raise BuildCancelled

    operators.landed_hooks.append(cancel)
    try:
        result = bpy.ops.object.adf_build(max_level=9, progressive=True)
    finally:
        operators.landed_hooks.remove(cancel)
    assert result == {"CANCELLED"}, result
    assert snapshot(obj.data) == before and not CACHE.previews()
    assert overlay([obj], cam, SIZE).drawn.sum() == previous
    _print("cancelled at level 6: the previous ADF is kept and drawn")


@draws
def case_progressive_modal_enter_keeps_the_level(tmp):
    """The modal build shows each landed level (timer events), Enter keeps the one drawn, the stats say so."""
    import time

    from bpy_helpers import add_shared_mesh, fresh_scene
    from cases_build import _drive, _event, _fake_modal_operator, _task_for

    from adf_addon.blender import operators, store
    from adf_addon.blender.job import BuildJob
    from adf_addon.blender.operators import Prepared
    from adf_addon.blender.overlay.cache import CACHE
    from adf_addon.shading.blender_info import init_gpu_background

    init_gpu_background()
    fresh_scene()
    obj = add_shared_mesh("stanford-bunny.obj")
    task = _task_for(obj, 9)
    task.progressive = True
    task.pack_fn = operators.gpu_pack_function(operators.get_prefs(), stored=False)
    job = BuildJob([task])
    op, context = _fake_modal_operator(job, Prepared(tasks=job.tasks))
    job.start()
    t0 = time.monotonic()
    while not getattr(op, "_shown", False):
        assert op.modal(context, _event("TIMER")) == {"RUNNING_MODAL"}, "finished before a level was shown"
        assert time.monotonic() - t0 < 60
        time.sleep(0.02)
    shown = CACHE.previews()
    assert len(shown) == 1 and next(iter(shown.values())).max_level in (4, 6), shown
    assert store.read_header(obj.data) is None  # drawn, not stored
    assert op.modal(context, _event("RET", "PRESS")) == {"RUNNING_MODAL"} and job.stop_requested
    assert _drive(op, context) == {"FINISHED"}
    header = store.read_header(obj.data)
    kept = header["stats"]["max_level"]
    assert kept in (4, 6) and store.load_adf(obj.data).max_level == kept, kept
    assert any("kept level" in message for _, message in op.reports), op.reports
    assert not CACHE.previews()
    print(f"PROGRESSIVE modal: Enter kept level {kept} of 9 after {time.monotonic() - t0:.2f} s", flush=True)
