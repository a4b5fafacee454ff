"""Registration cases: register/unregister cycles leave nothing behind."""


def _footprint():
    """Everything the add-on can leave in Blender, as comparable counts."""
    import bpy

    from adf_addon.blender import registration
    from adf_addon.blender.operators import draw_object_menu

    def ours(fn):
        return (getattr(fn, "__module__", "") or "").startswith("adf_addon")

    h = bpy.app.handlers
    lists = (h.depsgraph_update_post, h.load_pre, h.load_post, h.undo_post, h.redo_post)
    menu_funcs = getattr(bpy.types.VIEW3D_MT_object.draw, "_draw_funcs", None) or []
    return {
        "handlers": sum(ours(fn) for lst in lists for fn in lst),
        "draw_handlers": len(registration._DRAW_HANDLES),
        "menu": sum(1 for fn in menu_funcs if fn is draw_object_menu or ours(fn)),
        "types": sorted(n for n in dir(bpy.types) if "adf" in n.lower()),
        "pointers": [hasattr(bpy.types.Mesh, "adf_build"), hasattr(bpy.types.Object, "adf_display")],
        "operator": hasattr(bpy.ops.object, "adf_build") and "adf_build" in dir(bpy.ops.object),
    }


def case_register_cycle_50(tmp):
    import bpy

    import adf_addon
    from adf_addon.blender import registration

    before = _footprint()
    assert before["handlers"] == 0 and before["menu"] == 0 and not before["types"], before
    for i in range(50):
        adf_addon.register()
        on = _footprint()
        object_menus = sum(1 for menu, _fn in registration._menus() if menu is bpy.types.VIEW3D_MT_object)
        assert on["handlers"] == len(registration._handlers()) == 9 and on["menu"] == object_menus, (i, on)
        assert on["draw_handlers"] == 1 and all(on["pointers"]), (i, on)
        assert {"OBJECT_OT_adf_build", "OBJECT_OT_adf_delete", "VIEW3D_PT_adf"} <= set(on["types"]), on
        assert bpy.ops.object.adf_build.poll()
        adf_addon.unregister()
        off = _footprint()
        assert off["handlers"] == 0 and off["menu"] == 0 and not off["types"] and not any(off["pointers"]), (i, off)
        assert off["draw_handlers"] == 0, (i, off)
    # Still usable after all that.
    adf_addon.register()
    bpy.ops.mesh.primitive_monkey_add()
    assert bpy.ops.object.adf_build(max_level=3) == {"FINISHED"}
    adf_addon.unregister()
    assert _footprint()["handlers"] == 0


def case_unregister_after_partial_register(tmp):
    """A register that failed half-way can still be unregistered cleanly."""
    import bpy

    import adf_addon
    from adf_addon.blender import registration

    bpy.utils.register_class(registration.CLASSES[0])  # as if register() died after one class
    adf_addon.unregister()
    assert not _footprint()["types"]
    adf_addon.register()
    adf_addon.unregister()
    assert _footprint()["handlers"] == 0
