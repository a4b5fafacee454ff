"""Blender glue: the only package besides ``adf_addon.register`` that touches bpy.

Importing this package does not import bpy: the bpy-free helpers
(:mod:`.settings`, :mod:`.store`, :mod:`.job`) are importable and testable in
plain Python; :func:`register` and :func:`unregister` load the bpy modules
(:mod:`.registration`) on demand.
"""


def register():
    from . import registration

    registration.register()


def unregister():
    from . import registration

    registration.unregister()
