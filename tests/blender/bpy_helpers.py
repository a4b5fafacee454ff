"""Scene helpers shared by the background-mode cases (import only inside a case: it imports bpy)."""

from pathlib import Path

import bpy
import numpy as np
from stub_layout import StubLayout

import adf_addon
from adf_addon.blender import status, store

SHARED_MESHES = Path(__file__).resolve().parents[2] / ".." / "shared" / "meshes"
#: Small levels keep the whole suite fast; the core's own tests cover deep builds.
LEVEL = 5


def fresh_scene(register: bool = True) -> None:
    """An empty scene with the add-on registered from the source tree (once)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    if register and not hasattr(bpy.types.Mesh, "adf_build"):
        adf_addon.register()


def select_only(*objects) -> None:
    for obj in bpy.context.view_layer.objects:
        obj.select_set(False)
    for obj in objects:
        obj.select_set(True)
    bpy.context.view_layer.objects.active = objects[0] if objects else None


def add_monkey():
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.active_object
    select_only(obj)
    return obj


def add_mesh_object(name: str, vertices, faces):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(np.asarray(vertices, dtype=float).tolist(), [], np.asarray(faces, dtype=int).tolist())
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    select_only(obj)
    return obj


def add_shared_mesh(filename: str):
    """A real test mesh from ../shared/meshes, read with trimesh (never copied into the repo)."""
    import trimesh

    path = SHARED_MESHES / filename
    assert path.is_file(), f"test mesh missing: {path}"
    tm = trimesh.load(path, process=False, force="mesh")
    return add_mesh_object(Path(filename).stem, tm.vertices, tm.faces)


def build(*args, **kwargs):
    """``bpy.ops.object.adf_build`` with the test level unless given."""
    kwargs.setdefault("max_level", LEVEL)
    return bpy.ops.object.adf_build(*args, **kwargs)


def expect_error(fn, *fragments) -> str:
    """Run ``fn``; it must raise RuntimeError (an ERROR report in background mode) naming ``fragments``."""
    try:
        fn()
    except RuntimeError as exc:
        message = str(exc)
        for fragment in fragments:
            assert fragment in message, f"{fragment!r} not in error {message!r}"
        return message
    raise AssertionError(f"expected an error mentioning {fragments}")


def snapshot(mesh) -> dict:
    """Every byte of the stored ADF: header text and each array's bytes (pack included)."""
    out = {}

    def walk(group, prefix):
        for key in group.keys():
            value = group[key]
            if isinstance(value, str):
                out[prefix + key] = value
            elif hasattr(value, "keys"):
                walk(value, prefix + key + "/")
            else:
                out[prefix + key] = bytes(memoryview(value))

    if store.KEY in mesh.keys():
        walk(mesh[store.KEY], "")
    return out


def state_of(obj) -> status.Status:
    from adf_addon.blender.prefs import get_prefs

    return status.object_status(obj, bpy.context.evaluated_depsgraph_get(), get_prefs())


def data_counts() -> dict:
    """Sizes of the data collections a build could touch."""
    return {name: len(getattr(bpy.data, name)) for name in ("meshes", "objects", "collections", "libraries")}


def draw_panels(context=None) -> list:
    """Draw every ADF panel (and header) into a stub layout; returns the recorded calls."""
    from types import SimpleNamespace

    from adf_addon.blender import registration

    context = context or bpy.context
    calls = []
    for cls in registration.CLASSES:
        if not issubclass(cls, bpy.types.Panel):
            continue
        if hasattr(cls, "poll") and not cls.poll(context):
            continue
        fake = SimpleNamespace(layout=StubLayout())
        for method in ("draw_header", "draw"):
            if hasattr(cls, method):
                getattr(cls, method)(fake, context)
        calls.extend(fake.layout.calls)
    return calls
