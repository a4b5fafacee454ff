"""bpy alone, no add-on: what bpy 4.5's module teardown does with something left registered at exit.

    python tests/blender/bpy_teardown_repro.py MODE

Imports bpy, registers one thing (MODE), prints ``END <version> <MODE>`` and
lets the interpreter exit without unregistering it. Never imports the add-on.

Measured with bpy 4.5.17 and 4.5.18 (Linux, Python 3.11; 5.0.1, 5.2.6 and 5.3.1 exit 0 in every
mode), and the reason the add-on
unregisters itself from Python's ``atexit`` when bpy runs as a module
(``adf_addon/blender/registration.py``):

=================  ==================================================  ========
MODE               bpy 4.5.17                                           5.0.1
=================  ==================================================  ========
``none``           exit 0                                               exit 0
``draw_handler``   SIGSEGV (``cb_customdata_free`` → PyGILState_Ensure  exit 0
                   from the ``SpaceType`` static destructor)
``operator``       hangs forever (``~GlobalState`` destroys the sound   exit 0
                   thread's condition variable it still waits on)
``app_handler``    hangs forever (same)                                 exit 0
``timer``          hangs forever (same)                                 exit 0
``*_atexit``       the same, removed again by an ``atexit`` function:   exit 0
                   exit 0
=================  ==================================================  ========

Anything that keeps a Python object referenced from Blender's C side past
interpreter finalisation stops bpy 4.5 from running its own exit
(``WM_exit``) before the C++ static destructors; 5.0 fixed that.
``tests/blender/test_bpy_teardown.py`` runs this table.
"""

import atexit
import sys

import bpy


class OBJECT_OT_teardown_probe(bpy.types.Operator):
    bl_idname = "object.teardown_probe"
    bl_label = "Teardown Probe"

    def execute(self, context):
        return {"FINISHED"}


def callback(*_args):
    return None


def _timer():
    return 100.0


def add(kind: str):
    """Register one ``kind`` of thing; returns the function that removes it."""
    if kind == "draw_handler":
        handle = bpy.types.SpaceView3D.draw_handler_add(callback, (), "WINDOW", "POST_VIEW")
        return lambda: bpy.types.SpaceView3D.draw_handler_remove(handle, "WINDOW")
    if kind == "operator":
        bpy.utils.register_class(OBJECT_OT_teardown_probe)
        return lambda: bpy.utils.unregister_class(OBJECT_OT_teardown_probe)
    if kind == "app_handler":
        bpy.app.handlers.load_post.append(callback)
        return lambda: bpy.app.handlers.load_post.remove(callback)
    if kind == "timer":
        bpy.app.timers.register(_timer, first_interval=100.0)
        return lambda: bpy.app.timers.unregister(_timer)
    raise SystemExit(f"unknown mode {kind!r}")


def main(mode: str) -> None:
    if mode != "none":
        remove = add(mode.removesuffix("_atexit"))
        if mode.endswith("_atexit"):
            atexit.register(remove)
    print(f"END {bpy.app.version_string} {mode}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "none")
