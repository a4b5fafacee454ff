"""The overlay's draw function and the ``POST_VIEW`` callback that calls it.

:func:`draw_objects` is the whole overlay for any framebuffer: the 3D view's
callback passes the region's matrices, the tests and the demo pass a
camera's and bind a ``GPUOffScreen``. Per object with *Show ADF* on:

* **Over**: the ADF in the object's place, depth-biased by
  :data:`.transform.OVER_BIAS_CELLS` finest cells so it covers its own mesh
  (the two differ by the reconstruction error and would z-fight), while
  anything nearer still hides it;
* **Beside**: a copy shifted along world +X by 1.2 world-bounds widths, no bias;
* **Alone**: in place, no bias; the mesh itself is drawn as bounds
  (:mod:`.visibility`).

Collection instances (an empty's *Instancing › Collection*, nested ones too)
draw the ADFs of the instanced collection's mesh objects at the matrix
Blender draws each instance with (:func:`placements`), with the source
object's display settings, so a linked asset placed many times shows its ADF
at every placement. Instances made by geometry nodes are not drawn: Blender's
Python API reports their geometry under the node-tree's owner, with no link
to the object (and the ADF) they came from.

Every draw reads the object's ``adf_display`` afresh, so a property change
shows in the next redraw (the properties' update callbacks tag the 3D views).
Depth test ``LESS_EQUAL`` with depth writes: the tracer writes
``gl_FragDepth`` of its hits, so ADFs and meshes occlude each other. A draw
never raises: a failing object gets a message in the panel instead of a
traceback on every redraw.
"""

from __future__ import annotations

import traceback

import numpy as np

from ...core.errors import ADFError
from ...shading.query_paths import query_defines
from ...shading.trace_settings import TraceSettings
from ..stack.overlay import draw_stack
from . import programs, transform
from .cache import CACHE
from .trace_draw import draw_trace
from .wire_draw import draw_wire, wire_batch

#: ``adf_display.view`` -> the tracer's view mode (``OCTREE``: shaded, with the surface's cells as lines).
TRACE_VIEWS = {"SHADED": "shaded", "ITERATIONS": "iterations", "LEVELS": "levels", "NORMALS": "normals",
               "OCTREE": "shaded"}
#: Messages already printed to the console, so a persistent failure prints once.
_printed: set = set()


def trace_settings(display, entry) -> TraceSettings:
    """The tracer settings of one object's display properties (ε, iso, safety in local units)."""
    return TraceSettings(
        mode=TRACE_VIEWS[display.view],
        normals="smooth" if display.normals == "SMOOTH" else "gradient",
        iso=float(display.iso),
        eps=float(display.eps),
        max_iter=int(display.max_iterations),
        safety=float(display.safety_factor),
    )


#: Collection instances nested deeper than this are not followed (a collection may instance itself).
MAX_INSTANCE_DEPTH = 8


def placements(objects) -> list:
    """``[(mesh object, (4, 4) float64 world matrix)]``: what the overlay draws for ``objects``.

    Every mesh object showing its ADF at its own world matrix, and every such
    object of a collection instanced by one of ``objects`` at the instance's
    matrix: instancer world @ translation(-collection offset) @ object world
    (Blender's own instance matrix; the tests compare it with the depsgraph's
    ``object_instances``). Objects disabled in viewports are not instanced.
    """
    out = []

    def visit(objs, parent, depth):
        for obj in objs:
            world = transform.as_matrix(obj.matrix_world)
            if parent is not None:
                if obj.hide_viewport:
                    continue
                world = parent @ world
            if obj.type == "MESH" and obj.data is not None and obj.adf_display.show:
                out.append((obj, world))
            coll = obj.instance_collection if obj.instance_type == "COLLECTION" else None
            if coll is not None and depth < MAX_INSTANCE_DEPTH:
                offset = np.eye(4)
                offset[:3, 3] = -np.asarray(coll.instance_offset, dtype=np.float64)
                visit(coll.all_objects, world @ offset, depth + 1)

    visit(objects, None, 0)
    return out


def placement(obj, world, display, entry, view, projection):
    """``(camera, depth camera)``, object-space, to draw ``obj``'s ADF at ``world`` in its display mode.

    The depth camera differs only in Over mode, by the depth bias (see the module docstring).
    """
    if display.mode == "BESIDE":
        world = transform.beside_matrix(world, [tuple(c) for c in obj.bound_box])
    projection = transform.as_matrix(projection)
    camera = transform.object_camera(view, projection, world)
    if display.mode != "OVER":
        return camera, camera
    bias = transform.OVER_BIAS_CELLS * entry.finest_cell * transform.max_scale(world)
    return camera, transform.object_camera(view, transform.depth_biased(projection, view, world, entry.centre,
                                                                        bias), world)


def draw_object(obj, world, view, projection, viewport, budget_bytes: float) -> bool:
    """Draw one object's ADF at ``world`` ((4, 4), from :func:`placements`); whether anything was drawn."""
    drawn = draw_stack(obj, world, view, projection, viewport, budget_bytes, trace_settings, placement)
    if drawn is not None:  # an object with usable stack steps draws its combined field
        return drawn
    display = obj.adf_display
    entry = CACHE.entry_for(obj.data, budget_bytes)
    if entry is None:
        return False
    camera, depth_camera = placement(obj, world, display, entry, view, projection)
    if display.normals == "SMOOTH" and not entry.has_normals:
        CACHE.note(entry, "no packed normals: gradient shading; rebuild with Normals on")
    draw_trace(programs.program("trace", query_defines(entry.uniforms)), entry, camera, viewport,
               trace_settings(display, entry), depth_camera)
    if display.view == "OCTREE":  # the surface's cells over the shaded surface (see wire_draw)
        program = programs.program("octree_wire")
        batch = wire_batch(CACHE, entry, obj.data, program[1], budget_bytes, float(display.iso))
        if batch is not None:
            draw_wire(program, batch, entry, depth_camera)
    return True


def draw_objects(objects, view, projection, viewport, prefs) -> int:
    """Draw the ADF of every mesh object in ``objects`` that shows one, and of the collections they
    instance (:func:`placements`); how many were drawn.

    Args:
        objects: objects to consider (the callback passes ``context.visible_objects``).
        view, projection: (4, 4) world-to-view and view-to-clip matrices (mathutils or numpy).
        viewport: (x, y, width, height) of the bound framebuffer's viewport, pixels.
        prefs: the add-on preferences (``gpu_memory_mb``).
    """
    import gpu

    view = transform.as_matrix(view)
    budget = float(prefs.gpu_memory_mb) * 2**20
    saved = (gpu.state.depth_test_get(), gpu.state.depth_mask_get(), gpu.state.blend_get())
    drawn = 0
    try:
        gpu.state.depth_test_set("LESS_EQUAL")
        gpu.state.depth_mask_set(True)
        gpu.state.blend_set("NONE")
        for obj, world in placements(objects):
            try:
                drawn += draw_object(obj, world, view, projection, viewport, budget)
            except ADFError as exc:  # e.g. a singular world matrix (zero scale)
                _report(obj, f"Not drawn: {exc}", traceback_too=False)
            except Exception as exc:  # noqa: BLE001 - never raise from a draw, see the module docstring
                _report(obj, f"Not drawn: {type(exc).__name__}: {exc}", traceback_too=True)
    finally:
        gpu.state.depth_test_set(saved[0])
        gpu.state.depth_mask_set(saved[1])
        gpu.state.blend_set(saved[2])
    return drawn


def _report(obj, message: str, traceback_too: bool) -> None:
    CACHE.refuse_message(obj.data, message)
    if message not in _printed:
        _printed.add(message)
        print(f"ADF overlay, '{obj.name}': {message}")
        if traceback_too:
            traceback.print_exc()


def draw_callback() -> None:
    """The ``SpaceView3D`` ``POST_VIEW`` handler: the overlay in the region being drawn."""
    import bpy
    import gpu

    from ..prefs import get_prefs

    context = bpy.context
    rv3d, space = context.region_data, context.space_data
    if rv3d is None or space is None or not space.overlay.show_overlays:
        return  # the viewport's Overlays toggle hides the preview too
    objects = getattr(context, "visible_objects", None)  # this view's visibility (local view included)
    if objects is None:
        objects = [o for o in context.view_layer.objects if o.visible_get()]
    draw_objects(objects, rv3d.view_matrix, rv3d.window_matrix, gpu.state.viewport_get(), get_prefs(context))
