#!/usr/bin/env python3
"""Headless Blender demo: install the extension zip, build Suzanne's ADF, save it, draw the overlay to PNGs.

    .venv/bin/python scripts/blender_demo.py [--zip dist/adf_preview-….zip] [--out out] [--level 8]

What a user would do by hand, with Blender's ``bpy`` module in background
mode: the zip is installed into a throw-away user extension repository
(``BLENDER_USER_RESOURCES`` points at a temporary directory, so your own
Blender configuration is never touched), Suzanne is added and selected,
*Build ADF* runs, the file is saved as ``out/demo.blend`` and reopened, and
the overlay — the add-on's own viewport draw function, drawn into an
offscreen from a camera — is written to ``out/`` next to Blender's Workbench
render of the mesh.

``scripts/make_user_guide_images.py`` reuses the functions below.
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The extension's module once installed into the user repository.
REPO = "user_default"
MODULE = f"bl_ext.{REPO}.adf_preview"
#: Background of the PNGs (the offscreen and the Workbench render are transparent).
BACKGROUND = (0.93, 0.93, 0.93)
#: Where the demo camera looks at Suzanne from (she faces -Y), close enough for her to fill the frame.
EYE = (1.75, -3.8, 1.35)
#: The Beside pictures' camera (twice as wide as high): Suzanne and her ADF copy 1.2 widths to her right (+X).
BESIDE_EYE, BESIDE_TARGET = (2.9, -9.0, 2.4), (1.65, 0.0, 0.0)
#: Iteration cap of the heat map: the seed's Fig. 4.3 uses 64, so the ramp spreads over typical counts.
HEAT_MAP_CAP = 64
ZIP_PLATFORMS = {("Linux", "x86_64"): "linux_x64", ("Darwin", "arm64"): "macos_arm64",
                 ("Windows", "AMD64"): "windows_x64"}


# ------------------------------------------------------------------ set-up
#: The zip variant (scripts/build_extension.py) for the Python that runs this script: Blender 4.5-5.0
#: embed 3.11, 5.1 and later 3.13.
ZIP_VARIANTS = {(3, 11): "blender4.5", (3, 13): "blender5.1"}


def find_zip(dist: Path = ROOT / "dist") -> Path:
    """The zip of this platform and Python that ``scripts/build_extension.py`` wrote to ``dist``."""
    suffix = ZIP_PLATFORMS.get((platform.system(), platform.machine()))
    variant = ZIP_VARIANTS.get(sys.version_info[:2])
    zips = sorted(dist.glob(f"adf_preview-*-{variant}-{suffix}.zip")) if suffix and variant else []
    if not zips:
        raise SystemExit(f"blender_demo: no extension zip for this platform and Python "
                         f"{sys.version_info[0]}.{sys.version_info[1]} in {dist}; run scripts/build_extension.py first")
    return zips[-1]


def start_blender(user_dir: Path):
    """Import ``bpy`` with its user resources in ``user_dir`` (must happen before the first import)."""
    if "bpy" in sys.modules:
        raise RuntimeError("bpy was imported before BLENDER_USER_RESOURCES could be set")
    os.environ["BLENDER_USER_RESOURCES"] = str(user_dir)
    import bpy

    return bpy


def install_extension(bpy, zip_path: Path):
    """Install and enable the zip in the user repository; returns the add-on's package module."""
    result = bpy.ops.extensions.package_install_files(filepath=str(zip_path), repo=REPO, enable_on_install=True)
    if result != {"FINISHED"} or MODULE not in bpy.context.preferences.addons:
        raise SystemExit(f"blender_demo: installing {zip_path} failed ({result})")
    return importlib.import_module(MODULE)


def addon_module(name: str):
    """A module of the installed add-on, e.g. ``addon_module("blender.overlay.snapshot")``."""
    return importlib.import_module(f"{MODULE}.{name}")


def init_gpu(bpy) -> None:
    """Make ``gpu`` usable in background mode (``gpu.init`` or one tiny Workbench render), then an empty scene."""
    addon_module("shading.blender_info").init_gpu_background()
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.context.scene.view_settings.view_transform = "Standard"  # PNG colours as drawn, no tone mapping


def add_suzanne(bpy, level: int):
    """Suzanne, selected and active, with a freshly built ADF; returns ``(object, build seconds)``."""
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.active_object
    select_only(bpy, obj)
    t0 = time.perf_counter()
    result = bpy.ops.object.adf_build(max_level=level)
    if result != {"FINISHED"}:
        raise SystemExit(f"blender_demo: Build ADF returned {result}")
    return obj, time.perf_counter() - t0


def select_only(bpy, obj) -> None:
    """Make ``obj`` the only selected object and the active one (what Build ADF works on)."""
    for other in bpy.context.view_layer.objects:
        other.select_set(other is obj)
    bpy.context.view_layer.objects.active = obj


def add_camera(bpy, location=EYE, target=(0.0, 0.0, 0.0), lens: float = 50.0):
    """A camera at ``location`` looking at ``target``."""

    data = bpy.data.cameras.new("demo-camera")
    data.lens, data.clip_start, data.clip_end = lens, 0.1, 100.0
    cam = bpy.data.objects.new("demo-camera", data)
    bpy.context.scene.collection.objects.link(cam)
    aim(bpy, cam, location, target)
    return cam


def aim(bpy, cam, location, target=(0.0, 0.0, 0.0)) -> None:
    from mathutils import Vector

    cam.location = location
    cam.rotation_euler = (Vector(target) - Vector(location)).to_track_quat("-Z", "Y").to_euler()
    bpy.context.view_layer.update()


# ---------------------------------------------------------------- pictures
def on_background(rgba):
    """(H, W, 4) float RGBA over :data:`BACKGROUND` as (H, W, 4) uint8."""
    import numpy as np

    a = np.clip(rgba[..., 3:4], 0.0, 1.0)
    rgb = np.clip(rgba[..., :3], 0.0, 1.0) * a + np.asarray(BACKGROUND) * (1.0 - a)
    out = np.concatenate([rgb, np.ones_like(a)], axis=-1)
    return (out * 255.0 + 0.5).astype(np.uint8)


def write_png(path: Path, rgba) -> Path:
    """Write float RGBA (row 0 = top) over the background; returns ``path``."""
    addon_module("shading.png").write_png(str(path), on_background(rgba))
    return path


def side_by_side(*images):
    """Float RGBA images of equal height next to each other."""
    import numpy as np

    return np.concatenate(images, axis=1)


def workbench(bpy, cam, size, path: Path):
    """Blender's Workbench render of the scene through ``cam`` (float RGBA, row 0 = top), also saved to ``path``."""
    return addon_module("blender.overlay.reference").workbench_render(bpy.context.scene, cam, size, path)


def overlay(bpy, objects, cam, size, meshes=()):
    """The overlay of ``objects`` through ``cam`` — over the rasterised ``meshes`` (depth-tested) if any."""
    snapshot = addon_module("blender.overlay.snapshot")
    prefs = addon_module("blender.prefs").get_prefs()
    depsgraph = bpy.context.evaluated_depsgraph_get()
    view, projection = snapshot.camera_matrices(cam, depsgraph, size)
    steps = [snapshot.mesh_step(list(meshes), depsgraph, view, projection)] if meshes else []
    steps.append(snapshot.overlay_step(objects, view, projection, size, prefs))
    return snapshot.render(size, steps).color


def set_display(obj, **values) -> None:
    """Set ``obj.adf_display`` properties (e.g. ``mode="ALONE", view="LEVELS"``)."""
    for name, value in values.items():
        setattr(obj.adf_display, name, value)


def demo_pictures(bpy, obj, out: Path, size=(512, 512)) -> dict:
    """The README's pictures of ``obj`` (Suzanne with an ADF) in ``out``; name -> path."""
    cam = add_camera(bpy)
    paths = {}
    set_display(obj, show=False)
    mesh = workbench(bpy, cam, size, out / "mesh_workbench.png")
    paths["mesh (Workbench render)"] = write_png(out / "mesh_workbench.png", mesh)
    set_display(obj, show=True, mode="ALONE", view="SHADED")
    adf = overlay(bpy, [obj], cam, size)
    paths["overlay (ADF alone, shaded)"] = write_png(out / "adf_overlay.png", adf)
    paths["mesh | overlay side by side"] = write_png(out / "side_by_side.png", side_by_side(mesh, adf))
    set_display(obj, view="ITERATIONS", max_iterations=HEAT_MAP_CAP)
    paths[f"iteration heat map, cap {HEAT_MAP_CAP}"] = write_png(out / "iterations.png",
                                                                 overlay(bpy, [obj], cam, size))
    set_display(obj, max_iterations=256)
    for view, name in (("LEVELS", "levels"), ("NORMALS", "normals")):
        set_display(obj, view=view)
        paths[f"{name} view"] = write_png(out / f"{name}.png", overlay(bpy, [obj], cam, size))
    set_display(obj, view="OCTREE")
    paths["octree wire (cells on the surface)"] = write_png(out / "octree_wire.png", overlay(bpy, [obj], cam, size))
    set_display(obj, mode="BESIDE", view="SHADED")
    aim(bpy, cam, BESIDE_EYE, BESIDE_TARGET)
    wide = (2 * size[0], size[1])
    paths["Beside mode next to the mesh"] = write_png(out / "beside_mode.png", overlay(bpy, [obj], cam, wide, [obj]))
    set_display(obj, mode="OVER")
    return paths


def reload_and_draw(bpy, blend: Path, name: str, out: Path, size=(512, 512)) -> Path:
    """Reopen ``blend`` and draw ``name``'s ADF from the stored data (no rebuild); returns the PNG."""
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    obj = bpy.data.objects[name]
    set_display(obj, show=True, mode="ALONE", view="SHADED")
    cache = addon_module("blender.overlay.cache")
    uploads, packs = cache.COUNTERS["uploads"], cache.COUNTERS["packs"]
    path = write_png(out / "reloaded_overlay.png", overlay(bpy, [obj], add_camera(bpy), size))
    if cache.COUNTERS["uploads"] != uploads + 1 or cache.COUNTERS["packs"] != packs:
        raise SystemExit("blender_demo: the reloaded file was not drawn from its stored GPU pack")
    return path


# -------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--zip", type=Path, help="extension zip (default: this platform's zip in dist/)")
    ap.add_argument("--out", type=Path, default=ROOT / "out", help="output directory (default: out/)")
    ap.add_argument("--level", type=int, default=8, help="max octree level of the build (default 8)")
    ap.add_argument("--size", type=int, default=512, help="picture width and height in pixels (default 512)")
    args = ap.parse_args(argv)
    zip_path = (args.zip or find_zip()).resolve()
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    user_dir = Path(tempfile.mkdtemp(prefix="adf-demo-blender-"))
    try:
        bpy = start_blender(user_dir)
        install_extension(bpy, zip_path)
        print(f"blender_demo: installed {zip_path.name} into a temporary user repository ({user_dir})")
        init_gpu(bpy)
        obj, seconds = add_suzanne(bpy, args.level)
        stats = addon_module("blender.store").read_header(obj.data)["stats"]
        print(f"blender_demo: built Suzanne's ADF at level {args.level} in {seconds:.1f} s: "
              f"{stats['leaves']:,} leaves, {stats['bytes_total'] / 2**20:.2f} MiB stored")
        blend = out / "demo.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(blend))
        size = (args.size, args.size)
        paths = {"file with the ADF": blend, **demo_pictures(bpy, obj, out, size)}
        paths["overlay after reopening demo.blend"] = reload_and_draw(bpy, blend, obj.name, out, size)
        addon_module("blender.overlay.cache").CACHE.clear()  # free the textures before Blender exits
        print("blender_demo: wrote")
        for what, path in paths.items():
            print(f"  {path}  ({what})")
    finally:
        shutil.rmtree(user_dir, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
