"""Storage cases: save/reload, append/link, corrupt data, panel drawing."""

import contextlib
import io


def case_save_reload_bit_identical(tmp):
    import bpy
    from bpy_helpers import add_monkey, add_shared_mesh, build, fresh_scene, select_only, snapshot, state_of

    from adf_addon.blender import status, store

    fresh_scene()
    monkey = add_monkey()
    spot = add_shared_mesh("spot.obj")
    select_only(monkey, spot)
    assert build() == {"FINISHED"}
    before = {o.name: snapshot(o.data) for o in (monkey, spot)}
    monkey_name = monkey.name
    assert all(len(s) >= 4 for s in before.values())
    path = tmp / "saved.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    for name, snap in before.items():
        obj = bpy.data.objects[name]
        assert snapshot(obj.data) == snap, name
        assert store.load_adf(obj.data).leaf_count > 0
        assert state_of(obj).state == status.OK, (name, state_of(obj))
    # The handlers survived the load (persistent) and still track edits.
    obj = bpy.data.objects[monkey_name]
    obj.data.vertices[0].co.z += 0.1
    obj.data.update()
    bpy.context.view_layer.update()
    assert state_of(obj).state == status.STALE


def _library(tmp):
    """A .blend with one built Suzanne; returns (path, snapshot)."""
    import bpy
    from bpy_helpers import add_monkey, build, fresh_scene, snapshot

    fresh_scene()
    obj = add_monkey()
    build()
    path = tmp / "library.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path, snapshot(obj.data), obj.name


def case_append_and_link(tmp):
    import bpy
    from bpy_helpers import build, expect_error, fresh_scene, select_only, snapshot, state_of

    from adf_addon.blender import status, store

    path, snap, name = _library(tmp)
    for link in (False, True):
        fresh_scene()
        with bpy.data.libraries.load(str(path), link=link) as (src, dst):
            dst.objects = [name]
        obj = dst.objects[0]
        bpy.context.scene.collection.objects.link(obj)
        assert (obj.data.library is not None) == link
        assert snapshot(obj.data) == snap, f"link={link}"
        assert store.load_adf(obj.data).leaf_count > 0
        assert state_of(obj).state == status.OK, state_of(obj)
        if link:
            select_only(obj)
            expect_error(build, "linked from a library")
            assert bpy.ops.object.adf_delete() == {"CANCELLED"} and snapshot(obj.data) == snap
        saved = tmp / f"user-{link}.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(saved))
        bpy.ops.wm.open_mainfile(filepath=str(saved))
        assert snapshot(bpy.data.objects[name].data) == snap


def _corruptions(np):
    """name -> (function damaging mesh['adf'], fragment the message must contain)."""
    def set_root(value):
        def f(mesh):
            mesh["adf"] = value
        return f

    def set_item(key, value):
        def f(mesh):
            mesh["adf"][key] = value
        return f

    def edit_header(fn):
        def f(mesh):
            import json

            h = json.loads(mesh["adf"]["header"])
            fn(h)
            mesh["adf"]["header"] = json.dumps(h)
        return f

    def arrays(mesh):
        """The group as a dict of numpy copies in their stored dtypes (to_dict() would give lists)."""
        group = mesh["adf"]
        kinds = {"f": np.float32, "d": np.float64, "i": np.int32}
        return {k: group[k] if isinstance(group[k], str) or hasattr(group[k], "keys")
                else np.frombuffer(group[k], dtype=kinds[group[k].typecode]).copy() for k in group.keys()}

    def bad_octree(mesh):
        group = arrays(mesh)
        group["leaf_level"].view(np.uint8)[0] = 11  # deeper than max_level: breaks the depth-first cover
        mesh["adf"] = group

    def truncate(mesh):
        group = arrays(mesh)
        group["sample_value"] = group["sample_value"][:-5]
        mesh["adf"] = group

    return {
        "int": (set_root(5), "not ADF data"),
        "string": (set_root("junk"), "not ADF data"),
        "group without header": (set_root({"x": 1}), "no ADF header"),
        "json": (set_item("header", "{not json"), "not valid JSON"),
        "foreign": (edit_header(lambda h: h.update(format="something-else")), "foreign format"),
        "version": (edit_header(lambda h: h.update(version=99)), "version 99"),
        "npz header": (edit_header(lambda h: h["adf"].update(max_level="x")), "max_level"),
        "array type": (set_item("sample_value", [1, 2, 3]), "sample_value"),
        "missing array": (lambda m: m["adf"].pop("domain"), "domain"),
        "truncated": (truncate, "sample_value"),
        "octree": (bad_octree, "deeper than max_level"),
    }


def case_corrupt_data_is_reported(tmp):
    import bpy
    import numpy as np
    from bpy_helpers import add_monkey, build, draw_panels, fresh_scene, state_of

    from adf_addon.blender import registration, status, store
    from adf_addon.core.errors import StorageError

    for label, (damage, fragment) in _corruptions(np).items():
        fresh_scene()
        obj = add_monkey()
        build()
        damage(obj.data)
        try:
            store.load_adf(obj.data)
        except StorageError as exc:
            message = str(exc)
        else:
            raise AssertionError(f"{label}: damaged data loaded")
        assert fragment in message and "Suzanne" in message and "\n" not in message, (label, message)
        st = state_of(obj)
        if label != "octree":  # the cheap panel check does not validate the octree itself
            assert st.state == status.CORRUPT and fragment in st.message, (label, st)
        draw_panels()  # must not raise
        # Saving and loading such a file works; the load handler prints the problem.
        path = tmp / "corrupt.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(path))
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            bpy.ops.wm.open_mainfile(filepath=str(path))
            registration.check_loaded_adfs()
        if label != "octree":  # once from the load_post handler, once from the direct call
            assert out.getvalue().count("ADF: mesh 'Suzanne'") == 2, (label, out.getvalue())
        # A rebuild replaces the damaged data.
        obj = bpy.data.objects["Suzanne"]
        bpy.context.view_layer.objects.active = obj
        obj.select_set(True)
        assert build() == {"FINISHED"}, label
        assert store.load_adf(obj.data).leaf_count > 0 and state_of(obj).state == status.OK


def case_panels_draw_in_every_state(tmp):
    import bpy
    from bpy_helpers import add_monkey, build, draw_panels, fresh_scene

    fresh_scene()
    for _ in range(2):  # no active object, then an empty: only the mesh-independent panels draw
        calls = draw_panels()
        assert calls[0] == ("label", "The active object is not a mesh"), calls
        assert ("operator", "object.adf_build") not in calls and ("label", "No ADF") not in calls, calls
        bpy.ops.object.empty_add()
    obj = add_monkey()
    calls = draw_panels()
    assert ("label", "No ADF") in calls and ("operator", "object.adf_build") in calls
    build()
    calls = draw_panels()
    assert ("label", "Up to date") in calls and ("prop", "max_level") in calls and ("prop", "safety_factor") in calls
    assert any(c[0] == "label" and "KiB" in c[1] for c in calls if isinstance(c, tuple)), calls
    obj.data.adf_build.use_mesh_settings = False
    obj.data["adf"]["header"] = "{broken"
    assert any(c[0] == "label" and "not valid JSON" in c[1] for c in draw_panels() if isinstance(c, tuple))
    # The Object menu entries.
    from types import SimpleNamespace

    from stub_layout import StubLayout

    from adf_addon.blender.operators import draw_object_menu

    menu = SimpleNamespace(layout=StubLayout())
    draw_object_menu(menu, bpy.context)
    assert {("operator", "object.adf_build"), ("operator", "object.adf_delete"),
            ("operator", "object.adf_build_for_view")} <= set(menu.layout.calls)
