"""The one registration list, registered in order and unregistered in reverse.

Everything the add-on adds to Blender is in the five tables below (and the live-mode timer,
:mod:`.live.handlers`), so
:func:`unregister` cannot forget anything and calling it after a partial
:func:`register` (an exception half-way) still removes what was added.

bpy as a Python module (``import bpy``, ``bpy.app.module``) exits differently
from the Blender application. The application runs its own exit (``WM_exit``:
add-ons' space types, draw callbacks, the sound thread) before it finalises
Python; bpy 4.5's module skips that whenever something registered from Python
is still referenced by Blender when the interpreter ends, and its C++ static
destructors then crash (a draw handler: SIGSEGV in ``cb_customdata_free`` →
``PyGILState_Ensure``) or hang forever (an operator class, an app handler, a
timer: ``~GlobalState`` waits on the sound thread's condition variable) —
with bpy alone, no add-on (``tests/blender/bpy_teardown_repro.py``; 5.0 exits
cleanly). So in module mode :func:`register` also puts :func:`_before_python_exit`
on Python's ``atexit``: it unregisters the add-on while Blender is still whole,
as disabling it would. :func:`unregister` takes it off again. The application
never gets the hook: its quit path is already safe, and by the time Python runs
``atexit`` there the space types are gone.
"""

import atexit

import bpy
from bpy.app.handlers import persistent

from ..core.errors import StorageError
from . import export_ops, panel, status, store
from .live import handlers as live
from .operators import OBJECT_OT_adf_build, OBJECT_OT_adf_delete, draw_object_menu
from .overlay import handlers as overlay_handlers
from .overlay import programs as overlay_programs
from .overlay.cache import CACHE as OVERLAY_CACHE
from .overlay.draw import draw_callback
from .panel import VIEW3D_PT_adf, VIEW3D_PT_adf_build, VIEW3D_PT_adf_display, VIEW3D_PT_adf_stats, VIEW3D_PT_adf_view
from .prefs import ADFPreferences
from .props import ADFBuildSettings, ADFDisplaySettings
from .stack import ops as stack_ops
from .stack import overlay as stack_overlay
from .stack.panel import ADF_UL_stack_steps, VIEW3D_PT_adf_stack
from .stack.props import ADFStack, ADFStackStep
from .view_ops import OBJECT_OT_adf_build_for_view

#: Classes in registration order (property groups before what points to them,
#: parent panels before their children).
CLASSES = (
    ADFBuildSettings,
    ADFDisplaySettings,
    ADFStackStep,
    ADFStack,
    ADFPreferences,
    OBJECT_OT_adf_build,
    OBJECT_OT_adf_delete,
    OBJECT_OT_adf_build_for_view,
    export_ops.OBJECT_OT_adf_to_mesh,
    export_ops.OBJECT_OT_adf_export_vdb,
    stack_ops.OBJECT_OT_adf_stack_add,
    stack_ops.OBJECT_OT_adf_stack_remove,
    stack_ops.OBJECT_OT_adf_stack_move,
    stack_ops.OBJECT_OT_adf_stack_apply,
    ADF_UL_stack_steps,
    VIEW3D_PT_adf,
    VIEW3D_PT_adf_build,
    VIEW3D_PT_adf_stats,
    VIEW3D_PT_adf_display,
    VIEW3D_PT_adf_view,
    VIEW3D_PT_adf_stack,
    panel.VIEW3D_PT_adf_export,
)


@persistent
def check_loaded_adfs(*_args):
    """After a file loads: report damaged or foreign ADF data in the console; never raise.

    An exception here would not stop the load, but it would hide the real
    cause behind a traceback; the panel shows the same messages per object.
    """
    status.clear_cache()
    try:
        for mesh in bpy.data.meshes:
            try:
                store.read_header(mesh)
            except StorageError as exc:
                print(f"ADF: {exc}")
    except Exception as exc:  # noqa: BLE001 - see the docstring
        print(f"ADF: could not check the loaded ADFs: {exc!r}")


def _pointers():
    return (
        (bpy.types.Mesh, "adf_build", ADFBuildSettings),
        (bpy.types.Object, "adf_display", ADFDisplaySettings),
        (bpy.types.Object, "adf_stack", ADFStack),
    )


def _menus():
    return (
        (bpy.types.VIEW3D_MT_object, draw_object_menu),
        (bpy.types.VIEW3D_MT_object, export_ops.draw_object_menu),
        (bpy.types.TOPBAR_MT_file_export, export_ops.draw_export_menu),
    )


def _handlers():
    h = bpy.app.handlers
    return (
        (h.depsgraph_update_post, status.on_depsgraph_update),
        (h.load_post, check_loaded_adfs),
        (h.undo_post, status.clear_cache),
        (h.redo_post, status.clear_cache),
        (h.depsgraph_update_post, overlay_handlers.sweep_cache),
        (h.undo_post, overlay_handlers.sweep_cache),
        (h.redo_post, overlay_handlers.sweep_cache),
        (h.load_pre, overlay_handlers.clear_cache),
        (h.load_post, overlay_handlers.clear_cache),
        (h.depsgraph_update_post, live.on_depsgraph_update),
        (h.frame_change_post, live.mark_all_live),
        (h.undo_post, live.mark_all_live),
        (h.redo_post, live.mark_all_live),
        (h.load_pre, live.on_load_pre),
    )


def _draw_handlers():
    """``(space type, callback, region type, draw type)``: nothing GPU-related happens until a draw."""
    space, region, kind = overlay_handlers.DRAW_HANDLER
    return ((getattr(bpy.types, space), draw_callback, region, kind),)


#: Handles of the draw handlers added by :func:`register` (a draw handler is removed by its handle).
_DRAW_HANDLES: list = []


def _same_function(a, b) -> bool:
    """Equal, or the same function of a reloaded module (add-on disable/enable reloads it)."""
    return a is b or (getattr(a, "__module__", None), getattr(a, "__qualname__", None)) == (
        getattr(b, "__module__", None), getattr(b, "__qualname__", None))


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    for owner, name, group in _pointers():
        setattr(owner, name, bpy.props.PointerProperty(type=group))
    for menu, fn in _menus():
        menu.append(fn)
    for handlers, fn in _handlers():
        _remove_handler(handlers, fn)
        handlers.append(fn)
    _remove_draw_handlers()  # a second register() must not draw twice
    for space, fn, region, kind in _draw_handlers():
        _DRAW_HANDLES.append((space, space.draw_handler_add(fn, (), region, kind), region))
    live.start()  # the live-mode timer
    if getattr(bpy.app, "module", False):
        atexit.unregister(_before_python_exit)  # at most once, however often register() runs
        atexit.register(_before_python_exit)


def unregister():
    atexit.unregister(_before_python_exit)
    live.stop()  # the timer, and every live worker (waited for): nothing is written after this
    _remove_draw_handlers()
    for handlers, fn in reversed(_handlers()):
        _remove_handler(handlers, fn)
    for menu, fn in reversed(_menus()):
        menu.remove(fn)
    for owner, name, _group in reversed(_pointers()):
        if hasattr(owner, name):
            delattr(owner, name)
    for cls in reversed(CLASSES):
        if getattr(cls, "is_registered", False):
            bpy.utils.unregister_class(cls)
    status.clear_cache()
    _free_gpu_resources()


def _free_gpu_resources() -> None:
    """Drop every GPU object the add-on holds: the textures and line batches (cache), the shaders."""
    OVERLAY_CACHE.clear()  # the textures go with their last reference
    overlay_programs.clear()
    stack_overlay.clear()


def _before_python_exit() -> None:
    """Module mode only, from Python's ``atexit``: unregister before bpy 4.5's teardown would trip (see above)."""
    try:
        unregister()
    except Exception as exc:  # noqa: BLE001 - the process is ending: report, never raise from atexit
        print(f"ADF: could not unregister before exit: {exc!r}")


def _remove_draw_handlers():
    while _DRAW_HANDLES:
        space, handle, region = _DRAW_HANDLES.pop()
        space.draw_handler_remove(handle, region)


def _remove_handler(handlers, fn):
    for existing in list(handlers):
        if _same_function(existing, fn):
            handlers.remove(existing)
