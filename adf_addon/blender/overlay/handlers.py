"""The overlay's hooks into Blender: the ``POST_VIEW`` draw handler and the cache-freeing app handlers.

``registration.py`` adds and removes all of them from its tables. Freeing:

* :func:`sweep_cache` (``depsgraph_update_post``, ``undo_post``, ``redo_post``):
  entries no object shows any more — deleted objects, *Show ADF* turned off,
  a rebuilt ADF, undo to another ADF — are dropped. It runs only while the
  cache holds something, and only looks at mesh objects' two properties and
  headers (about 0.15 ms per shown object).
* :func:`clear_cache` (``load_pre``, ``load_post``): a file load replaces every
  data-block, so nothing cached can be used again.
"""

from __future__ import annotations

from bpy.app.handlers import persistent

from .cache import CACHE, live_keys

#: ``(space type name, region type, draw type)`` of the overlay's draw handler.
DRAW_HANDLER = ("SpaceView3D", "WINDOW", "POST_VIEW")


@persistent
def sweep_cache(*_args):
    import bpy

    if len(CACHE) or CACHE.has_refusals():
        CACHE.sweep(live_keys(bpy.data.objects))


@persistent
def clear_cache(*_args):
    from ..stack import overlay as stack_overlay

    CACHE.clear()
    stack_overlay.clear()
