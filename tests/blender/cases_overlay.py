"""Overlay cases: the add-on's draw function in an offscreen, against Blender's own renders.

Each case prints its measurements (``OVERLAY ...`` lines) so a run by hand
(``python tests/blender/run_case.py overlay_silhouettes_level8``) shows the
numbers behind the thresholds.
"""

from case_marks import draws

SIZE = (512, 512)
#: Where the test camera looks at Suzanne from (about 6.5 units away: she fills ~40% of the frame).
EYE = (2.6, -5.6, 2.0)


def _print(*parts):
    print("OVERLAY", *parts, flush=True)


@draws
def case_overlay_silhouettes_level8(tmp):
    """Level-8 Suzanne: IoU >= 0.99 against Workbench, unscaled, non-uniformly scaled, mirrored."""
    import bpy
    import numpy as np
    from overlay_scene import add_camera, overlay, save_png, start_with_monkey, view_depth, workbench_mask

    from adf_addon.blender.overlay import reference
    from adf_addon.blender.overlay.cache import CACHE

    obj = start_with_monkey(8)
    cam = add_camera(EYE)
    transforms = {
        "unit": ((1.0, 1.0, 1.0), (0.0, 0.0, 0.0)),
        "non-uniform": ((1.6, 0.7, 1.25), (0.3, 0.0, 0.5)),
        # Suzanne is symmetric in x: mirror y (she then faces away) to make the mirroring visible.
        "negative": ((1.0, -1.0, 1.0), (0.0, 0.0, 0.6)),
        "negative non-uniform": ((-1.3, 0.8, -0.9), (0.0, 0.4, -0.3)),
    }
    for name, (scale, rotation) in transforms.items():
        obj.scale, obj.rotation_euler = scale, rotation
        obj.adf_display.show = False
        bpy.context.view_layer.update()
        reference_mask = workbench_mask(cam, SIZE, tmp / f"workbench-{name.replace(' ', '-')}.png")
        obj.adf_display.show = True
        obj.adf_display.mode = "ALONE"
        frame = overlay([obj], cam, SIZE)
        save_png(tmp / f"overlay-{name.replace(' ', '-')}.png", frame.color)
        score = reference.iou(reference_mask, frame.drawn)
        _print(f"iou level 8 {name}: {score:.4f} ({np.count_nonzero(reference_mask)} px)")
        assert np.count_nonzero(reference_mask) > 20_000, name
        assert score >= 0.99, (name, score)
        if name == "unit":
            from overlay_scene import matrices, meshes_only

            mesh = meshes_only([obj], cam, SIZE)
            both = mesh.drawn & frame.drawn
            projection = matrices(cam, SIZE)[1]
            error = np.abs(view_depth(frame.depth[both], projection) - view_depth(mesh.depth[both], projection))
            finest = CACHE.entry_for(obj.data, 2**40).finest_cell
            p50, p99 = np.percentile(error / finest, [50, 99])
            _print(f"depth ADF vs mesh raster, finest cells: p50 {p50:.3f} p99 {p99:.3f} (cell {finest:.5f})")
            assert reference.iou(reference_mask, mesh.drawn) > 0.999  # the mesh raster matches Workbench
            assert p99 < 2.0, p99


@draws
def case_overlay_depth_composite(tmp):
    """ADF and meshes occlude each other: the composite holds the nearer of the two, both ways round."""
    import bpy
    import numpy as np
    from overlay_scene import add_camera, aim, is_red, matrices, meshes_only, overlay, start_with_monkey, view_depth

    from adf_addon.blender.overlay.cache import CACHE

    obj = start_with_monkey(6)
    obj.adf_display.show = True
    obj.adf_display.mode = "BESIDE"
    cam = add_camera((9.0, -4.0, 1.5), target=(1.6, 0.0, 0.0))
    size = (320, 320)
    for eye, nearer in (((9.0, -4.0, 1.5), "adf"), ((-6.0, -4.0, 1.5), "mesh")):
        aim(cam, eye, target=(1.6, 0.0, 0.0))
        adf = overlay([obj], cam, size)
        mesh = meshes_only([obj], cam, size)
        both = overlay([obj], cam, size, meshes=[obj])
        drawn = adf.drawn | mesh.drawn
        assert np.array_equal(both.drawn, drawn)
        assert np.allclose(both.depth[drawn], np.minimum(adf.depth, mesh.depth)[drawn], atol=1e-7)
        overlap = adf.drawn & mesh.drawn
        adf_front = overlap & (adf.depth < mesh.depth)
        mesh_front = overlap & (mesh.depth < adf.depth)
        assert not np.any(is_red(both) & adf_front) and np.all(is_red(both)[mesh_front])
        _print(f"beside copy {nearer} nearer: overlap {np.count_nonzero(overlap)} px, ADF in front "
               f"{np.count_nonzero(adf_front)}, mesh in front {np.count_nonzero(mesh_front)}")
        winners = adf_front if nearer == "adf" else mesh_front
        assert np.count_nonzero(winners) > 0.95 * np.count_nonzero(overlap) > 500, nearer

    # Over: the ADF covers its own mesh (depth bias) but a nearer mesh still hides it.
    obj.adf_display.mode = "OVER"
    bpy.ops.mesh.primitive_plane_add(size=1.2, location=(0.9, -1.6, 0.0), rotation=(1.5708, 0.0, 0.0))
    plane = bpy.context.active_object
    aim(cam, (0.0, -6.5, 0.0))
    own = meshes_only([obj], cam, size)
    occluder = meshes_only([plane], cam, size)
    obj.adf_display.mode = "ALONE"  # the same ADF without the bias: its true depth
    alone = overlay([obj], cam, size)
    obj.adf_display.mode = "OVER"
    both = overlay([obj], cam, size, meshes=[obj, plane])
    red = is_red(both)
    hidden = occluder.drawn & alone.drawn
    # Where the ADF competes with its own mesh only and both show the same surface (depths within a
    # finest cell; near silhouettes the ADF may show a farther surface than the mesh's edge does).
    projection = matrices(cam, size)[1]
    gap = np.abs(view_depth(own.depth, projection) - view_depth(alone.depth, projection))
    same = own.drawn & alone.drawn & ~occluder.drawn & (gap < CACHE.entry_for(obj.data, 2**40).finest_cell)
    assert np.all(red[occluder.drawn]), "the plane in front must hide the ADF"
    covered = np.count_nonzero(~red[same]) / np.count_nonzero(same)
    _print(f"over: plane hides {np.count_nonzero(hidden)} ADF px; the ADF covers {covered:.4f} of "
           f"{np.count_nonzero(same)} px where it and its mesh show the same surface")
    assert np.count_nonzero(hidden) > 1000 and covered > 0.999, covered


@draws
def case_overlay_views_and_settings(tmp):
    """Every view draws, and the display properties (iso, ε, cap, safety, normals) act on the next draw."""
    import numpy as np
    from overlay_scene import add_camera, overlay, start_with_monkey

    from adf_addon.blender.overlay import visibility
    from adf_addon.blender.overlay.cache import CACHE
    from adf_addon.shading import palette

    obj = start_with_monkey(5, normals=True)
    cam = add_camera(EYE)
    size = (192, 192)
    display = obj.adf_display
    before = obj.display_type
    display.show = True
    display.mode = "ALONE"
    assert obj.display_type == visibility.HIDDEN_DISPLAY and display.mesh_hidden
    display.mode = "OVER"
    assert obj.display_type == before and not display.mesh_hidden

    pictures = {}
    for view in ("SHADED", "ITERATIONS", "LEVELS", "NORMALS", "OCTREE"):
        display.view = view
        frame = overlay([obj], cam, size)
        assert np.count_nonzero(frame.drawn) > 2000, view
        pictures[view] = frame.color
    names = list(pictures)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not np.allclose(pictures[a], pictures[b], atol=0.02), (a, b)

    display.view = "SHADED"
    area = {}
    for iso in (-0.05, 0.0, 0.05):
        display.iso = iso
        area[iso] = np.count_nonzero(overlay([obj], cam, size).drawn)
    _print(f"iso offset surface areas: {area}")
    assert area[-0.05] < area[0.0] < area[0.05]
    display.iso = 0.0

    def mean_iterations():
        frame = overlay([obj], cam, size)
        c = frame.color[frame.drawn][:, :3]
        capped = np.all(np.abs(c - palette.CAPPED_COLOR) < 1e-3, axis=1)
        ramp = palette.ITER_LAST - palette.ITER_FIRST
        t = np.clip((c - palette.ITER_FIRST) @ ramp / (ramp @ ramp), 0.0, 1.0)
        return 1 + t * (display.max_iterations - 1), capped

    display.view = "ITERATIONS"
    base, _ = mean_iterations()
    display.safety_factor = 0.5
    slow, _ = mean_iterations()
    display.safety_factor = 0.9
    display.eps = 0.02
    loose, _ = mean_iterations()
    display.eps = 1e-4
    display.max_iterations = 3
    _, capped = mean_iterations()
    _print(f"mean iterations: default {base.mean():.2f}, safety 0.5 {slow.mean():.2f}, eps 0.02 "
           f"{loose.mean():.2f}; cap 3: {capped.mean():.3f} capped")
    assert slow.mean() > base.mean() > loose.mean() and capped.mean() > 0.5
    display.max_iterations = 256

    display.view = "SHADED"
    display.normals = "GRADIENT"
    gradient = overlay([obj], cam, size).color
    display.normals = "SMOOTH"
    smooth = overlay([obj], cam, size).color
    assert not np.allclose(gradient, smooth, atol=0.01)
    assert CACHE.report(obj.data)[0] == "CHECKMARK", CACHE.report(obj.data)


@draws
def case_overlay_cache_lifecycle(tmp):
    """Shared entries for linked duplicates, sweeps on delete, budget refusals, clears on load and unregister."""
    import bpy
    from bpy_helpers import draw_panels, select_only
    from overlay_scene import add_camera, aim, overlay, start_with_monkey

    import adf_addon
    from adf_addon.blender import prefs, registration
    from adf_addon.blender.overlay import cache

    CACHE = cache.CACHE
    obj = start_with_monkey(4)
    cam = add_camera(EYE)
    size = (96, 96)
    obj.adf_display.show = True
    twin = obj.copy()  # a linked duplicate: same mesh data-block
    bpy.context.scene.collection.objects.link(twin)
    twin.location.x += 3.0
    twin.adf_display.show = True
    bpy.ops.mesh.primitive_cube_add(location=(0.0, 3.0, 0.0))
    cube = bpy.context.active_object
    select_only(cube)
    assert bpy.ops.object.adf_build(max_level=4) == {"FINISHED"}
    cube.adf_display.show = True
    uploads = cache.COUNTERS["uploads"]
    overlay([obj, twin, cube], cam, size)
    assert len(CACHE) == 2 and cache.COUNTERS["uploads"] == uploads + 2, CACHE.keys()
    overlay([obj, twin, cube], cam, size)
    assert cache.COUNTERS["uploads"] == uploads + 2  # cached: nothing uploaded again

    bpy.data.objects.remove(obj)
    bpy.context.view_layer.update()  # depsgraph_update_post sweeps
    assert len(CACHE) == 2  # the twin still shows the shared mesh
    bpy.data.objects.remove(cube)
    bpy.context.view_layer.update()
    assert len(CACHE) == 1 and CACHE.live_entries() == 1
    aim(cam, (EYE[0] + 3.0, EYE[1], EYE[2]), target=twin.location)

    # A rebuild replaces the mesh's entry instead of adding one.
    select_only(twin)
    assert bpy.ops.object.adf_build(max_level=3) == {"FINISHED"}
    overlay([twin], cam, size)
    assert len(CACHE) == 1 and CACHE.live_entries() == 1

    # Over the budget: not drawn, and the panel says why.
    saved = prefs.DEFAULTS.gpu_memory_mb
    prefs.DEFAULTS.gpu_memory_mb = 1e-4  # 105 bytes: below any pack (a level-3 brick pack is ~1 KiB)
    CACHE.clear()
    frame = overlay([twin], cam, size)
    assert not frame.drawn.any() and len(CACHE) == 0
    icon, text = CACHE.report(twin.data)
    assert icon == "ERROR" and "budget" in text, text
    bpy.context.view_layer.objects.active = twin
    assert any(text in str(call) for call in draw_panels()), "the Display panel must show the refusal"
    prefs.DEFAULTS.gpu_memory_mb = saved
    frame = overlay([twin], cam, size)
    assert frame.drawn.any() and len(CACHE) == 1, (frame.drawn.sum(), CACHE.keys(), CACHE.report(twin.data))

    # File load clears everything.
    names = twin.name, cam.name
    path = tmp / "lifecycle.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    assert len(CACHE) == 0 and CACHE.live_entries() == 0

    # Register/unregister cycles free every cached texture.
    for _ in range(5):
        twin, cam = (bpy.data.objects[n] for n in names)
        assert overlay([twin], cam, size).drawn.any()
        assert len(CACHE) == 1 and len(registration._DRAW_HANDLES) == 1
        adf_addon.unregister()
        assert len(CACHE) == 0 and CACHE.live_entries() == 0 and not registration._DRAW_HANDLES
        adf_addon.register()
        assert len(registration._DRAW_HANDLES) == 1
    _print(f"lifecycle: {cache.COUNTERS['uploads']} uploads in all, none alive after unregister")


@draws
def case_overlay_save_reload_no_rebuild(tmp):
    """After save and reload the overlay draws from the stored pack: no build, no packing, same pixels."""
    import importlib

    import bpy
    import numpy as np
    from overlay_scene import add_camera, overlay, start_with_monkey

    from adf_addon.blender import job, prefs, store
    from adf_addon.blender.overlay import cache

    obj = start_with_monkey(5)
    obj.adf_display.show = True
    cam = add_camera(EYE)
    size = (160, 160)
    before = overlay([obj], cam, size)
    stats_before = store.read_header(obj.data)["stats"]
    path = tmp / "reload.blend"
    names = obj.name, cam.name
    bpy.ops.wm.save_as_mainfile(filepath=str(path))

    calls = {"build": 0, "pack": 0}
    pack_module = importlib.import_module("adf_addon.gpu.pack")  # adf_addon.gpu.pack is also the function
    real_run_task, real_pack = job.run_task, pack_module.pack

    def counting_run_task(*args, **kwargs):
        calls["build"] += 1
        return real_run_task(*args, **kwargs)

    def counting_pack(*args, **kwargs):
        calls["pack"] += 1
        return real_pack(*args, **kwargs)

    job.run_task, pack_module.pack = counting_run_task, counting_pack
    try:
        bpy.ops.wm.open_mainfile(filepath=str(path))
        assert len(cache.CACHE) == 0
        obj, cam = (bpy.data.objects[n] for n in names)
        packs = cache.COUNTERS["packs"]
        after = overlay([obj], cam, size)
        entry = cache.CACHE.entry_for(obj.data, 2**40)
        assert entry.source == "stored pack" and cache.COUNTERS["packs"] == packs
        assert entry.trace_bounds and entry.trace_bounds == store.load_pack(obj.data).extra["trace_bounds"]
        assert calls == {"build": 0, "pack": 0}, calls
        assert store.read_header(obj.data)["stats"] == stats_before  # build time stat unchanged
        assert np.array_equal(before.color, after.color) and np.array_equal(before.depth, after.depth)

        # Without a stored pack the overlay packs once at draw time — still no build.
        prefs.DEFAULTS.store_gpu_pack = False
        bpy.ops.mesh.primitive_cube_add(location=(0.0, 0.0, 3.0))
        cube = bpy.context.active_object
        assert bpy.ops.object.adf_build(max_level=3) == {"FINISHED"}
        assert store.load_pack(cube.data) is None
        calls["build"] = 0
        cube.adf_display.show = True
        overlay([cube], cam, size)
        overlay([cube], cam, size)
        assert cache.CACHE.entry_for(cube.data, 2**40).source == "packed at draw time"
        assert calls == {"build": 0, "pack": 1}, calls
    finally:
        job.run_task, pack_module.pack = real_run_task, real_pack
        prefs.DEFAULTS.store_gpu_pack = True
    _print("reload: drawn from the stored pack, pixel-identical, no build and no packing")


@draws
def case_overlay_collection_instances(tmp):
    """An ADF mesh in an excluded collection, placed twice by collection-instancing empties (one nested):
    each instance's ADF is drawn where Blender draws the instance, exactly as the source moved there."""
    import bpy
    import numpy as np
    from overlay_scene import add_camera, overlay, save_png, start_with_monkey

    from adf_addon.blender.overlay import transform
    from adf_addon.blender.overlay.draw import placements

    obj = start_with_monkey(5)
    obj.location, obj.rotation_euler = (0.2, 0.0, 0.1), (0.0, 0.0, 0.4)
    obj.adf_display.show = True
    obj.adf_display.mode = "ALONE"
    src = bpy.data.collections.new("asset")
    bpy.context.scene.collection.children.link(src)
    for coll in list(obj.users_collection):
        coll.objects.unlink(obj)
    src.objects.link(obj)
    src.instance_offset = (0.1, -0.2, 0.0)
    bpy.context.view_layer.layer_collection.children["asset"].exclude = True
    first = bpy.data.objects.new("instance-a", None)
    first.instance_type, first.instance_collection = "COLLECTION", src
    first.location, first.rotation_euler, first.scale = (-1.6, 0.0, 0.0), (0.0, 0.3, 0.0), (0.8, 0.8, 0.8)
    nest = bpy.data.collections.new("nest")
    holder = bpy.data.objects.new("instance-b", None)
    holder.instance_type, holder.instance_collection = "COLLECTION", src
    holder.location = (1.7, 0.0, 0.0)
    nest.objects.link(holder)
    outer = bpy.data.objects.new("instance-outer", None)
    outer.instance_type, outer.instance_collection = "COLLECTION", nest
    outer.location = (0.0, 0.0, 0.3)
    for empty in (first, outer):
        bpy.context.scene.collection.objects.link(empty)
    bpy.context.view_layer.update()
    visible = [o for o in bpy.context.view_layer.objects if o.visible_get()]
    assert obj not in visible  # only the instances show it

    found = placements(visible)
    assert [o for o, _ in found] == [obj, obj], found
    # The matrices are the depsgraph's own instance matrices.
    depsgraph = bpy.context.evaluated_depsgraph_get()
    truth = [transform.as_matrix(i.matrix_world) for i in depsgraph.object_instances
             if i.is_instance and i.object.original == obj]
    assert len(truth) == 2
    for _, world in found:
        assert min(np.abs(world - t).max() for t in truth) < 1e-6, (world, truth)

    cam = add_camera((0.0, -9.0, 1.0), target=(0.0, 0.0, 0.2))
    frame = overlay(visible, cam, (256, 256))
    save_png(tmp / "instances.png", frame.color)
    # The same pictures drawn from the source itself moved to each instance matrix.
    pieces = []
    bpy.context.view_layer.layer_collection.children["asset"].exclude = False
    for _, world in found:
        obj.matrix_world = world.T.tolist()  # mathutils takes rows
        bpy.context.view_layer.update()
        pieces.append(overlay([obj], cam, (256, 256)).drawn)
    assert pieces[0].sum() > 1000 and pieces[1].sum() > 1000
    assert not np.any(pieces[0] & pieces[1])  # two separate places
    # Pixel for pixel, up to float rounding: the matrices set back from the instances' differ in the last
    # bits, and the level-5 Suzanne's parts thinner than a cell are sheet leaves with a 0.05-cell shell,
    # whose sub-pixel edges can flip a pixel (measured: 1 of 6592).
    assert np.count_nonzero(frame.drawn ^ (pieces[0] | pieces[1])) <= max(2, 0.001 * frame.drawn.sum())
    # Disabled in viewports: the instances do not show it.
    obj.hide_viewport = True
    assert placements(visible) == []


def _store_as_version(store, obj, pack, version):
    """Store ``pack`` on ``obj``'s mesh with the header an older add-on (pack ``version``) wrote."""
    real = store.PACK_VERSION
    store.PACK_VERSION = version
    try:
        store.store_pack(obj.data, pack, keep_samples=True)  # versions before 4 stored every texture
    finally:
        store.PACK_VERSION = real


@draws
def case_overlay_draws_packs_of_the_previous_format(tmp):
    """A .blend saved before pack version 2 (the hash layout, no brick samplers) still draws: the overlay
    packs the ADF at draw time, says a rebuild stores the compact pack, and a rebuild does. Version-2
    (before sheet leaves) and version-3 packs (every texture stored) draw as stored; versions 4 and 5 (rim
    leaves) store no sample textures and make them again from the ADF, bit for bit."""
    import bpy
    import numpy as np
    from overlay_scene import add_camera, overlay, start_with_monkey

    from adf_addon.blender import store
    from adf_addon.blender.overlay import cache
    from adf_addon.gpu.pack import pack

    obj = start_with_monkey(5)
    obj.adf_display.show = True
    cam = add_camera(EYE)
    size = (120, 120)
    new = overlay([obj], cam, size)
    stored = store.load_pack(obj.data, copy=True)
    assert stored.extra["layout"] == "brick" and stored.header["version"] == store.PACK_VERSION == 5
    assert stored.textures["adf_bricks"].dtype == np.uint16
    assert "adf_bricks" not in obj.data["adf"]["pack"].keys() and "adf_bricks" in stored.header["from_samples"]

    # What version 3 wrote: every texture, no sample list. Read as it is: the same pixels, no packing.
    _store_as_version(store, obj, {"textures": stored.textures, "uniforms": stored.uniforms, **stored.extra}, 3)
    assert "adf_bricks" in obj.data["adf"]["pack"].keys() and not store.pack_is_outdated(obj.data)
    cache.CACHE.clear()
    packs = cache.COUNTERS["packs"]
    assert np.array_equal(new.color, overlay([obj], cam, size).color) and cache.COUNTERS["packs"] == packs

    # The overlay hands the shader the pack's uniforms with their types: the sheet shell's half
    # thickness stays a float (this Suzanne has sheet leaves), the coarse ends ivec4 lists.
    entry = cache.CACHE.entry_for(obj.data, 2**40)
    assert stored.uniforms["adf_sheet_split"] >= 0 and entry.uniforms["adf_sheet_half"] == stored.uniforms[
        "adf_sheet_half"] > 0
    assert entry.uniforms["adf_coarse_ends_lo"] == stored.uniforms["adf_coarse_ends_lo"]

    # What version 2 wrote (before sheet leaves): the pack without the sheet sampler and uniforms.
    # It is read as it is, completed as "no sheet leaves": no packing at draw time, and the same
    # pixels as the same sheetless textures stored whole by version 3.
    sheetless = {"textures": {**stored.textures, "adf_sheet_masks": np.zeros((1, 1, 1), np.float32)},
                 "uniforms": {**stored.uniforms, **store.SHEETLESS["uniforms"]}, **stored.extra}
    _store_as_version(store, obj, sheetless, 3)
    cache.CACHE.clear()
    plain = overlay([obj], cam, size)
    v2 = {"textures": {k: v for k, v in stored.textures.items() if k != "adf_sheet_masks"},
          "uniforms": {k: v for k, v in stored.uniforms.items() if not k.startswith("adf_sheet_")}, **stored.extra}
    _store_as_version(store, obj, v2, 2)
    assert not store.pack_is_outdated(obj.data) and store.load_pack(obj.data).uniforms["adf_sheet_split"] == -1
    cache.CACHE.clear()
    packs = cache.COUNTERS["packs"]
    again = overlay([obj], cam, size)
    assert cache.COUNTERS["packs"] == packs, cache.CACHE.entry_for(obj.data, 2**40).source
    assert np.array_equal(plain.color, again.color) and not np.array_equal(plain.color, new.color)

    # What version 1 wrote: a hash-layout pack of the four old samplers, header version 1.
    old = pack(store.load_adf(obj.data), layout="hash")
    old.textures = {k: v for k, v in old.textures.items() if k in ("adf_hash", "adf_leaves", "adf_normals", "adf_grid")}
    _store_as_version(store, obj, old, 1)
    assert store.pack_is_outdated(obj.data) and store.load_pack(obj.data) is None
    path = tmp / "old-pack.blend"
    names = obj.name, cam.name
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    obj, cam = (bpy.data.objects[n] for n in names)
    packs = cache.COUNTERS["packs"]
    again = overlay([obj], cam, size)
    assert cache.COUNTERS["packs"] == packs + 1
    entry = cache.CACHE.entry_for(obj.data, 2**40)
    assert entry.source.startswith("packed at draw time") and "Build ADF again" in entry.source
    icon, text = cache.CACHE.report(obj.data)
    assert icon == "CHECKMARK" and "older format" in text
    # The fresh pack is the default layout's: the same picture as the stored brick pack gave.
    assert np.array_equal(new.color, again.color)
    # A rebuild stores the current format again.
    obj.data.adf_build.max_level = 5
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    assert bpy.ops.object.adf_build(max_level=4) == {"FINISHED"}
    assert not store.pack_is_outdated(obj.data) and store.load_pack(obj.data).extra["layout"] == "brick"
    _print("old pack formats: version 2 drawn as stored; version 1 from a fresh pack with a rebuild note;"
           " a rebuild stores the current version")
