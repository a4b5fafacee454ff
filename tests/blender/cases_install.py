"""The installed-zip path: install the built extension into bpy's user repository, use it, disable, remove.

The extension ships libigl and trimesh, no scipy (see adf_addon/core/libigl.py);
the case blocks the test venv's own copies, so it passes only if the zip's
wheels are enough. ``ADF_TEST_ZIP`` is the zip for this Blender's Python
(``blender4.5`` or ``blender5.1``); the other Python's zip must be refused
(``ADF_TEST_OTHER_ZIP``, when set). The level-8 overlay is checked against
Workbench (IoU >= 0.99), survives save and reopen pixel for pixel, and its
mask is written to ``ADF_TEST_FRAME`` (when set) so the harness can compare
Blender 5.3's Vulkan and OpenGL pictures.
"""

import importlib
import importlib.abc
import importlib.machinery
import os
import sys
from pathlib import Path

from case_marks import draws

BUNDLED_TOP_LEVEL = ("igl", "scipy", "trimesh")
#: Enable/disable cycles through Blender's preferences (the source-tree cycles: cases_registration).
PREFERENCE_CYCLES = 5


class _OnlyFromExtensionWheels(importlib.abc.MetaPathFinder):
    """Import the bundled dependencies from the extension's site-packages, never from the venv.

    The test venv has libigl, scipy and trimesh too; without this the case
    would pass even if the zip's wheels were missing or broken. scipy is not
    in the zip, so here it cannot be imported at all, as in a user's Blender.
    """

    def __init__(self, site: Path):
        self.site = str(site)

    def find_spec(self, name, path=None, target=None):
        if name not in BUNDLED_TOP_LEVEL:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, [self.site])
        if spec is None:
            raise ImportError(f"{name} is not installed in the extension's site-packages {self.site}")
        return spec


#: The overlay against Workbench in the installed case: picture size and the IoU it must reach.
WORKBENCH_SIZE = (256, 256)
WORKBENCH_IOU = 0.99


@draws
def case_installed_zip(tmp):
    import bpy
    from cases_registration import _Counted, _diff, footprint

    zip_path = os.environ.get("ADF_TEST_ZIP")
    assert zip_path and Path(zip_path).is_file(), "set ADF_TEST_ZIP to a zip from scripts/build_extension.py"
    extensions = Path(bpy.utils.user_resource("EXTENSIONS"))
    assert extensions.resolve().is_relative_to(tmp.resolve()), f"refusing to install outside {tmp}: {extensions}"
    assert not any(m.split(".")[0] in BUNDLED_TOP_LEVEL for m in sys.modules), "imported too early"
    module = "bl_ext.user_default.adf_preview"
    installed = extensions / "user_default" / "adf_preview"

    other = os.environ.get("ADF_TEST_OTHER_ZIP")
    if other:
        _refused(other, installed)
    with _Counted() as counted:
        before = footprint(counted, full=True, package=module)
        result = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default",
                                                          enable_on_install=True)
        assert result == {"FINISHED"}, result
        assert module in bpy.context.preferences.addons, list(bpy.context.preferences.addons.keys())
        site = extensions / ".local" / "lib" / f"python{sys.version_info[0]}.{sys.version_info[1]}" / "site-packages"
        assert (site / "igl").is_dir() and (site / "trimesh").is_dir(), site
        assert not (site / "scipy").exists(), "the extension must not ship scipy"
        sys.meta_path.insert(0, _OnlyFromExtensionWheels(site))

        prefs = bpy.context.preferences.addons[module].preferences
        assert prefs is not None and type(prefs).__name__ == "ADFPreferences"
        from stub_layout import OwnLayout

        drawn = OwnLayout(prefs)
        type(prefs).draw(drawn, bpy.context)
        assert ("prop", "gpu_memory_mb") in drawn.layout.calls and ("prop", "max_level") in drawn.layout.calls
        resources = importlib.import_module(f"{module}.resources")
        shaders = resources.shaders_dir()
        assert shaders.resolve().is_relative_to(installed.resolve()), shaders
        assert not (installed / "tests").exists()

        importlib.import_module(f"{module}.shading.blender_info").init_gpu_background()  # the factory camera
        bpy.ops.wm.read_homefile(use_empty=True)
        bpy.ops.mesh.primitive_monkey_add()
        obj = bpy.context.active_object
        assert bpy.ops.object.adf_build(max_level=5) == {"FINISHED"}
        assert "adf" in obj.data.keys()
        store = sys.modules[f"{module}.blender.store"]
        assert store.load_adf(obj.data).leaf_count > 0

        # Build for View with the real preferences (their scene GPU budget), and its panel drawing them.
        assert ("prop", "scene_gpu_budget_mb") in drawn.layout.calls
        import math
        from types import SimpleNamespace

        from stub_layout import StubLayout

        cam = bpy.data.objects.new("view-camera", bpy.data.cameras.new("view-camera"))
        bpy.context.scene.collection.objects.link(cam)
        cam.location, cam.rotation_euler = (0.0, -8.0, 0.0), (math.pi / 2, 0.0, 0.0)
        bpy.context.scene.camera = cam
        bpy.context.view_layer.update()
        assert bpy.ops.object.adf_build_for_view(max_level=6) == {"FINISHED"}
        assert store.read_header(obj.data)["stats"]["view"]["measured_pixel_error"] > 0
        panel = SimpleNamespace(layout=StubLayout())
        sys.modules[f"{module}.blender.panel"].VIEW3D_PT_adf_view.draw(panel, bpy.context)
        assert ("prop", "scene_gpu_budget_mb") in panel.layout.calls, panel.layout.calls
        # ADF to Mesh checks the result's connectivity, which needs no scipy either (export/mesh_check.py).
        assert bpy.ops.object.adf_to_mesh() == {"FINISHED"}
        assert f"{obj.name} ADF mesh" in bpy.data.objects, sorted(bpy.data.objects.keys())
        import igl

        assert Path(igl.__file__).resolve().is_relative_to(site.resolve()), igl.__file__
        assert "scipy" not in sys.modules and "scipy.sparse" not in sys.modules  # the stand-in is gone again
        bpy.data.objects[f"{obj.name} ADF mesh"].hide_render = True
        cam = _camera()
        obj, cam = _workbench_and_reopen(module, obj, cam, tmp)
        for i in range(PREFERENCE_CYCLES):
            assert _draw(module, obj, cam) > 50, i
            assert len(sys.modules[f"{module}.blender.overlay.cache"].CACHE) == 1, i
            bpy.ops.preferences.addon_disable(module=module)
            assert not hasattr(bpy.types.Mesh, "adf_build") and "adf_build" not in dir(bpy.ops.object)
            off = footprint(counted, package=module, full=(i == 0))
            assert not _diff(before, off), (i, _diff(before, off))
            bpy.ops.preferences.addon_enable(module=module)
            assert "adf_build" in dir(bpy.ops.object), i

        # Loading another file with the extension enabled and an ADF on the GPU, then removing it.
        assert _draw(module, obj, cam) > 50
        bpy.ops.wm.read_homefile(use_empty=True)
        assert len(sys.modules[f"{module}.blender.overlay.cache"].CACHE) == 0
        result = bpy.ops.extensions.package_uninstall(repo_index=_repo_index("user_default"), pkg_id="adf_preview")
        assert result == {"FINISHED"}, result
        assert module not in bpy.context.preferences.addons and not installed.exists()
        after = footprint(counted, full=True, package=module)
        assert not _diff(before, after), _diff(before, after)
        assert counted.really_removed() == [], counted.really_removed()
    print(f"INSTALL {PREFERENCE_CYCLES} preference cycles and removal: nothing left")


def _refused(zip_path: str, installed: Path) -> None:
    """The other Python's zip is refused by this Blender with a message naming the versions, and installs nothing.

    Blender's operator returns FINISHED and reports the refusal as an ERROR line (measured on 4.5.18,
    5.2.6, 5.3.1); what counts is that line and that nothing was installed or enabled.
    """
    import bpy
    from cases_extremes import captured_output

    with captured_output() as out:
        bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    lines = [line for line in out.text.splitlines() if line.startswith("ERROR adf_preview:")]
    assert lines and "Blender version" in lines[0], out.text[-2000:]
    assert not installed.exists(), installed
    assert "bl_ext.user_default.adf_preview" not in bpy.context.preferences.addons
    print(f"INSTALL refused {Path(zip_path).name}: {lines[0]}")


def _workbench_and_reopen(module: str, obj, cam, tmp: Path):
    """Level-8 Build ADF, the overlay against Workbench, save, reopen, the same pixels again.

    Returns the reopened ``(object, camera)``: the file's own, the old ones are gone with the old file.
    """
    import bpy
    import numpy as np

    reference = importlib.import_module(f"{module}.blender.overlay.reference")
    store = sys.modules[f"{module}.blender.store"]
    for other in bpy.context.view_layer.objects:
        other.select_set(other == obj)
    bpy.context.view_layer.objects.active = obj
    assert bpy.ops.object.adf_build(max_level=8) == {"FINISHED"}
    obj.adf_display.show = False
    bpy.context.view_layer.update()
    mask = reference.silhouette(reference.workbench_render(bpy.context.scene, cam, WORKBENCH_SIZE,
                                                           tmp / "workbench.png"))
    obj.adf_display.show = True
    drawn = _frame(module, obj, cam, WORKBENCH_SIZE).drawn
    score = reference.iou(mask, drawn)
    print(f"INSTALL overlay vs Workbench, level 8, {WORKBENCH_SIZE[0]}x{WORKBENCH_SIZE[1]}: IoU {score:.4f} "
          f"({int(drawn.sum())} / {int(mask.sum())} px)")
    assert mask.sum() > 5000 and score >= WORKBENCH_IOU, score
    frame_path = os.environ.get("ADF_TEST_FRAME")
    if frame_path:
        np.save(frame_path, drawn)
    built = store.load_adf(obj.data)

    path = tmp / "installed.blend"
    name, cam_name = obj.name, cam.name
    assert bpy.ops.wm.save_as_mainfile(filepath=str(path)) == {"FINISHED"}
    assert bpy.ops.wm.open_mainfile(filepath=str(path)) == {"FINISHED"}
    obj, cam = bpy.data.objects[name], bpy.data.objects[cam_name]
    reopened = store.load_adf(obj.data)
    assert reopened.leaf_count == built.leaf_count
    assert np.array_equal(reopened.sample_value, built.sample_value)
    again = _frame(module, obj, cam, WORKBENCH_SIZE).drawn
    assert np.array_equal(again, drawn), int((again != drawn).sum())
    print(f"INSTALL saved and reopened {path.name}: {reopened.leaf_count} leaves, the same pixels")
    return obj, cam


def _repo_index(module: str) -> int:
    import bpy

    repos = bpy.context.preferences.extensions.repos
    return next(i for i, repo in enumerate(repos) if repo.module == module)


def _camera():
    import bpy
    from mathutils import Vector

    data = bpy.data.cameras.new("install-camera")
    cam = bpy.data.objects.new("install-camera", data)
    bpy.context.scene.collection.objects.link(cam)
    cam.location = (2.6, -5.6, 2.0)
    cam.rotation_euler = (-Vector(cam.location)).to_track_quat("-Z", "Y").to_euler()
    bpy.context.view_layer.update()
    return cam


def _frame(module: str, obj, cam, size):
    """The installed extension's overlay of ``obj`` from ``cam`` (its own modules, not the source's)."""
    import bpy

    snapshot = importlib.import_module(f"{module}.blender.overlay.snapshot")
    prefs = importlib.import_module(f"{module}.blender.prefs").get_prefs()
    view, projection = snapshot.camera_matrices(cam, bpy.context.evaluated_depsgraph_get(), size)
    obj.adf_display.show = True
    return snapshot.render(size, [snapshot.overlay_step([obj], view, projection, size, prefs)])


def _draw(module: str, obj, cam) -> int:
    """Pixels the installed extension's overlay draws of ``obj`` from ``cam`` at 48 x 48."""
    return int(_frame(module, obj, cam, (48, 48)).drawn.sum())
