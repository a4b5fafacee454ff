#!/usr/bin/env python3
"""Regenerate the pictures of ``docs/user-guide.md`` in ``docs/images/`` (never edit them by hand).

    .venv/bin/python scripts/build_extension.py        # if dist/ has no zip yet
    .venv/bin/python scripts/make_user_guide_images.py [--zip ZIP] [--out docs/images] [--size 320]

Same set-up as the demo (``scripts/blender_demo.py``, whose functions this
reuses): the extension zip installed into a temporary user repository, the
Build ADF operator, and the overlay's own draw function rendered offscreen.
Also writes ``builds.json``: the stats of the builds shown, which the guide quotes.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import blender_demo as demo  # noqa: E402 - the script directory first

OUT = demo.ROOT / "docs" / "images"


def check_fresh(zip_path: Path) -> Path:
    """``zip_path``, unless a source file of the extension is newer (the pictures would show old code)."""
    built = zip_path.stat().st_mtime
    sources = [p for d in ("adf_addon", "shaders") for p in (demo.ROOT / d).rglob("*")
               if p.is_file() and "__pycache__" not in p.parts]
    newer = [p for p in sources if p.stat().st_mtime > built]
    if newer:
        raise SystemExit(f"make_user_guide_images: {zip_path.name} is older than {newer[0].relative_to(demo.ROOT)}; "
                         "run scripts/build_extension.py first")
    return zip_path


def picture(bpy, obj, cam, size, meshes=(), **display):
    """The overlay of ``obj`` with ``display`` settings applied first (float RGBA)."""
    demo.set_display(obj, **display)
    return demo.overlay(bpy, [obj], cam, size, meshes)


def level_pictures(bpy, obj, cam, size, out: Path) -> dict:
    """Suzanne rebuilt at levels 4, 6 and 8, traced side by side; returns each build's stats."""
    store = demo.addon_module("blender.store")
    demo.select_only(bpy, obj)
    images, stats = [], {}
    for level in (4, 6, 8):
        assert bpy.ops.object.adf_build(max_level=level) == {"FINISHED"}
        s = store.read_header(obj.data)["stats"]
        stats[level] = {k: s.get(k) for k in ("leaves", "samples", "bytes_total", "build_seconds", "max_error")}
        stats[level]["band_max_error"] = ((s.get("error") or {}).get("band") or {}).get("max")
        stats[level]["gpu_bytes"] = demo.addon_module("blender.store").pack_info(obj.data)["extra"]["bytes"]
        images.append(picture(bpy, obj, cam, size, show=True, mode="ALONE", view="SHADED"))
    demo.write_png(out / "levels_4_6_8.png", demo.side_by_side(*images))
    return stats


def stack_pictures(bpy, obj, cam, size, out: Path) -> list:
    """Suzanne's operation stack: a smooth union with a sphere, then a cylinder cut through her head, live; the
    iterations view of the same; and the live stack beside its applied bake."""
    demo.select_only(bpy, obj)
    assert bpy.ops.object.adf_build(max_level=8) == {"FINISHED"}
    operands = []
    for add, where in ((lambda: bpy.ops.mesh.primitive_uv_sphere_add(radius=0.45, segments=64, ring_count=32),
                        (0.75, -0.2, 0.55)),
                       (lambda: bpy.ops.mesh.primitive_cylinder_add(radius=0.22, depth=3.0, vertices=64),
                        (0.0, 0.0, 0.35))):
        add()
        other = bpy.context.active_object
        other.location = where
        other.rotation_euler = (1.5708, 0.0, 0.0) if len(operands) else (0.0, 0.0, 0.0)
        demo.select_only(bpy, other)
        assert bpy.ops.object.adf_build(max_level=8) == {"FINISHED"}
        other.hide_set(True)
        operands.append(other)
    demo.select_only(bpy, obj)
    assert bpy.ops.object.adf_stack_add(operation="UNION") == {"FINISHED"}
    obj.adf_stack.steps[0].operand, obj.adf_stack.steps[0].blend = operands[0], 0.15
    union = picture(bpy, obj, cam, size, show=True, mode="ALONE", view="SHADED")
    assert bpy.ops.object.adf_stack_add(operation="DIFFERENCE") == {"FINISHED"}
    obj.adf_stack.steps[1].operand = operands[1]
    cut = picture(bpy, obj, cam, size)
    heat = picture(bpy, obj, cam, size, view="ITERATIONS", max_iterations=demo.HEAT_MAP_CAP)
    demo.set_display(obj, view="SHADED", max_iterations=256)
    assert bpy.ops.object.adf_stack_apply() == {"FINISHED"}
    applied = picture(bpy, obj, cam, size)
    paths = [demo.write_png(out / "stack_live.png", demo.side_by_side(union, cut)),
             demo.write_png(out / "stack_iterations.png", heat),
             demo.write_png(out / "stack_applied.png", demo.side_by_side(cut, applied))]
    for other in operands:
        bpy.data.objects.remove(other)
    return paths


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--zip", type=Path, help="extension zip (default: this platform's zip in dist/)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--size", type=int, default=320, help="side of each picture in pixels")
    args = ap.parse_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    size = (args.size, args.size)
    user_dir = Path(tempfile.mkdtemp(prefix="adf-guide-blender-"))
    try:
        bpy = demo.start_blender(user_dir)
        demo.install_extension(bpy, check_fresh((args.zip or demo.find_zip()).resolve()))
        demo.init_gpu(bpy)
        obj, _seconds = demo.add_suzanne(bpy, 8)
        cam = demo.add_camera(bpy)
        written = []

        def save(name, rgba):
            written.append(demo.write_png(out / name, rgba))

        demo.set_display(obj, show=False)
        mesh = demo.workbench(bpy, cam, size, out / "mesh_workbench.png")
        adf = picture(bpy, obj, cam, size, show=True, mode="ALONE", view="SHADED")
        save("mesh_workbench.png", mesh)
        save("side_by_side.png", demo.side_by_side(mesh, adf))
        for view in ("SHADED", "ITERATIONS", "LEVELS", "NORMALS", "OCTREE"):
            cap = demo.HEAT_MAP_CAP if view == "ITERATIONS" else 256
            save(f"view_{view.lower()}.png", picture(bpy, obj, cam, size, view=view, max_iterations=cap))
        save("cap_8.png", picture(bpy, obj, cam, size, view="ITERATIONS", max_iterations=8))
        demo.set_display(obj, view="SHADED", max_iterations=256)
        save("iso_offsets.png", demo.side_by_side(*(picture(bpy, obj, cam, size, iso=iso)
                                                    for iso in (-0.06, 0.0, 0.06))))
        demo.set_display(obj, iso=0.0)

        # Over: the ADF covers its own mesh, a nearer object still hides it.
        bpy.ops.mesh.primitive_cube_add(size=0.8, location=(0.75, -1.2, -0.2))
        cube = bpy.context.active_object
        save("mode_over_occluded.png", picture(bpy, obj, cam, size, [obj, cube], mode="OVER"))
        bpy.data.objects.remove(cube)
        demo.aim(bpy, cam, demo.BESIDE_EYE, demo.BESIDE_TARGET)
        save("mode_beside.png", picture(bpy, obj, cam, (2 * size[0], size[1]), [obj], mode="BESIDE"))
        demo.aim(bpy, cam, demo.EYE)

        # Non-uniform and mirroring scales: the overlay follows the object's full transform.
        images = []
        for scale in ((1.25, 0.8, 0.9), (1.0, -1.0, 1.0)):
            obj.scale = scale
            bpy.context.view_layer.update()
            images.append(picture(bpy, obj, cam, size, mode="ALONE"))
        obj.scale = (1.0, 1.0, 1.0)
        save("scaled.png", demo.side_by_side(*images))

        stats = level_pictures(bpy, obj, cam, size, out)
        written += stack_pictures(bpy, obj, cam, size, out)
        written.append(out / "levels_4_6_8.png")
        (out / "builds.json").write_text(json.dumps(stats, indent=2, sort_keys=True) + "\n")
        written.append(out / "builds.json")
        demo.addon_module("blender.overlay.cache").CACHE.clear()
        print("make_user_guide_images: wrote")
        for path in written:
            print(f"  {path}")
    finally:
        shutil.rmtree(user_dir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
