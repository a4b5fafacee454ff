"""ADF authoring and GPU preview for Blender.

This package is both the Blender extension (``register``/``unregister`` pull
in the bpy glue lazily, so nothing here imports bpy) and a plain Python
library with a command line (``python -m adf_addon``).
"""


def register():
    """Blender entry point: register the add-on's classes, menus and handlers."""
    from . import blender

    blender.register()


def unregister():
    """Blender entry point: undo everything :func:`register` did."""
    from . import blender

    blender.unregister()
