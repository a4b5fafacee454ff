"""The .blend a scene of many ADFs makes, per GPU layout, and that it reopens and draws as before (bpy).

    python -m benchmarks.gpu_memory.blend_size --out DIR [--suzannes 20] [--spheres 20] [--level 7]
        [--layouts hash,brick+samples,brick,brick+samples@distinct,brick@distinct]

For every layout (in this one bpy process, so the same meshes and settings):
an empty scene gets the Suzannes and UV spheres (each its own mesh
data-block), all selected, **one** *Build ADF* at ``--level``, the stored
packs in that layout (the operator's packer is swapped for
``pack(adf, layout=...)``: ``hash`` is what the add-on stored before the brick
layout, ``brick+samples`` the brick packs with every texture (pack version 3),
``brick`` what it stores now: the brick packs without the textures that are the
ADF's samples again, made anew on load); the overlay draws every object from one
camera; the file is saved (uncompressed, Blender's default; and a compressed
copy, *File › Compress*), the uncompressed one reopened and drawn again. Prints one JSON object:
per layout the file size, the bytes of the stored ADF arrays and packs, the
build seconds, the seconds from opening the file to its first overlay frame, and
whether the reopened file drew pixel-identically from its stored packs (no build, no packing).

``@distinct`` rows scale every mesh a little differently (1 + 0.013 i, 1 - 0.007 i, 1 + 0.005 i),
so no two ADFs are alike: in the issue's scene 20 copies of one Suzanne and 20 of one sphere let
a compressor store each copy as a reference to the first (Blender's zstd does, within its window),
which the distinct scene shows apart from what the layout itself saves.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
import time
from pathlib import Path


def _scene(suzannes: int, spheres: int, distinct: bool = False):
    import bpy
    from mathutils import Matrix

    objs = []
    for i in range(suzannes + spheres):
        x, y = (i % 8) * 3.0, (i // 8) * 3.0
        if i < suzannes:
            bpy.ops.mesh.primitive_monkey_add(location=(x, y, 0.0))
        else:
            bpy.ops.mesh.primitive_uv_sphere_add(location=(x, y, 0.0))
        obj = bpy.context.active_object
        if distinct:  # every mesh its own shape: no ADF repeats another's bytes
            obj.data.transform(Matrix.Diagonal((1 + 0.013 * i, 1 - 0.007 * i, 1 + 0.005 * i, 1.0)))
        objs.append(obj)
    for o in bpy.context.view_layer.objects:
        o.select_set(o in objs)
    bpy.context.view_layer.objects.active = objs[0]
    return objs


def _camera(objs):
    import bpy
    from mathutils import Vector

    lo = Vector([min(o.location[k] for o in objs) for k in range(3)])
    hi = Vector([max(o.location[k] for o in objs) for k in range(3)])
    centre = (lo + hi) / 2
    data = bpy.data.cameras.new("blend-size-camera")
    data.clip_start, data.clip_end = 0.1, 500.0
    cam = bpy.data.objects.new("blend-size-camera", data)
    bpy.context.scene.collection.objects.link(cam)
    cam.location = centre + Vector((0.0, -1.4 * (hi - lo).length - 6.0, 0.8 * (hi - lo).length + 4.0))
    cam.rotation_euler = (centre - cam.location).to_track_quat("-Z", "Y").to_euler()
    bpy.context.view_layer.update()
    return cam


def _draw(objs, cam, size):
    import bpy

    from adf_addon.blender.overlay import snapshot
    from adf_addon.blender.prefs import get_prefs

    view, projection = snapshot.camera_matrices(cam, bpy.context.evaluated_depsgraph_get(), size)
    return snapshot.render(size, [snapshot.overlay_step(objs, view, projection, size, get_prefs())])


def _stored_bytes(meshes) -> dict:
    """Bytes of the arrays in the ID properties: the ADF's and the pack's (what the .blend holds)."""
    from adf_addon.blender import store

    adf = pack = 0
    for mesh in meshes:
        assert store.read_header(mesh) is not None
        group = mesh[store.KEY]
        adf += sum(memoryview(group[k]).nbytes for k in group.keys() if k not in (store.HEADER_KEY, store.PACK_KEY))
        if store.PACK_KEY in group.keys():
            stored = group[store.PACK_KEY]
            pack += sum(memoryview(stored[k]).nbytes for k in stored.keys() if k != store.HEADER_KEY)
    return {"adf_arrays": adf, "packs": pack}


_GPU_READY: list = []


def run_layout(layout: str, out: Path, suzannes: int, spheres: int, level: int, size=(320, 200)) -> dict:
    import bpy
    import numpy as np

    import adf_addon
    from adf_addon.blender import operators, prefs
    from adf_addon.blender.overlay import cache
    from adf_addon.gpu.pack import pack
    from adf_addon.shading.blender_info import init_gpu_background

    if not _GPU_READY:
        bpy.ops.wm.read_homefile()  # the factory scene's camera serves the one Workbench render
        init_gpu_background()
        _GPU_READY.append(True)
    bpy.ops.wm.read_homefile(use_empty=True)
    if not hasattr(bpy.types.Mesh, "adf_build"):
        adf_addon.register()
    layout, _, scene = layout.partition("@")
    objs = _scene(suzannes, spheres, distinct=scene == "distinct")
    real, keep = operators.gpu_pack_function, prefs.DEFAULTS.store_gpu_samples
    packer = layout.split("+")[0]
    operators.gpu_pack_function = lambda prefs: functools.partial(pack, layout=packer)
    prefs.DEFAULTS.store_gpu_samples = layout.endswith("+samples")  # registered from a checkout: the defaults
    try:
        t0 = time.perf_counter()
        assert bpy.ops.object.adf_build(max_level=level) == {"FINISHED"}
        build_s = time.perf_counter() - t0
    finally:
        operators.gpu_pack_function, prefs.DEFAULTS.store_gpu_samples = real, keep
    for o in objs:
        o.adf_display.show = True
    cam = _camera(objs)
    names = [o.name for o in objs], cam.name
    before = _draw(objs, cam, size)
    stored = _stored_bytes([o.data for o in objs])
    stem = f"adfs-{layout.replace('+', '-')}-{scene or 'copies'}"
    path, packed_path = out / f"{stem}.blend", out / f"{stem}-compressed.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(packed_path), compress=True, copy=True)
    compressed_bytes = os.path.getsize(packed_path)
    bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=False)
    file_bytes = os.path.getsize(path)

    packs_before = cache.COUNTERS["packs"]
    t0 = time.perf_counter()
    bpy.ops.wm.open_mainfile(filepath=str(path))
    objs = [bpy.data.objects[n] for n in names[0]]
    cam = bpy.data.objects[names[1]]
    after = _draw(objs, cam, size)
    reopen_s = time.perf_counter() - t0
    sources = {cache.CACHE.entry_for(o.data, 2**40).source for o in objs}
    return {
        "layout": layout, "scene": scene or "copies", "objects": len(objs), "level": level, "file_bytes": file_bytes,
        "file_mib": file_bytes / 2**20, "compressed_bytes": compressed_bytes,
        "compressed_mib": compressed_bytes / 2**20, "stored": stored, "build_seconds": build_s,
        "reopen_draw_seconds": reopen_s,
        "leaves": int(sum(o.data["adf"] and json.loads(o.data["adf"]["header"])["stats"]["leaves"] for o in objs)),
        "drawn_pixels": int((before.color[..., 3] > 0).sum()),
        "reopened_identical": bool(np.array_equal(before.color, after.color)
                                   and np.array_equal(before.depth, after.depth)),
        "reopened_sources": sorted(sources), "packed_at_draw_after_reopen": cache.COUNTERS["packs"] - packs_before,
    }


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, help="folder for the .blend files")
    ap.add_argument("--suzannes", type=int, default=20)
    ap.add_argument("--spheres", type=int, default=20)
    ap.add_argument("--level", type=int, default=7)
    ap.add_argument("--layouts", default="hash,brick+samples,brick,brick+samples@distinct,brick@distinct")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [run_layout(layout, out, args.suzannes, args.spheres, args.level) for layout in args.layouts.split(",")]
    print(json.dumps(rows))


if __name__ == "__main__":
    main(sys.argv[1:])
