"""The viewport overlay: each visible object's ADF sphere-traced in the 3D view.

Modules, one job each:

* :mod:`.transform` — object-space cameras, the Beside offset, the Over depth
  bias (pure numpy, no bpy);
* :mod:`.upload` — numpy arrays to ``gpu.types.GPUTexture``;
* :mod:`.cache` — GPU textures per mesh data-block, the memory budget, the
  messages the panel shows;
* :mod:`.programs` — the ``trace`` and ``octree_wire`` shaders, compiled once
  from ``shaders/`` through :mod:`adf_addon.shading.blender_info`;
* :mod:`.trace_draw`, :mod:`.wire_draw` — one object's ADF as a traced
  surface or as its octree's edges;
* :mod:`.draw` — the draw function (every visible object, all display modes)
  and the ``POST_VIEW`` callback around it;
* :mod:`.visibility` — the *Alone* mode's hiding of the mesh;
* :mod:`.handlers` — the draw handler and the app handlers that free the cache;
* :mod:`.snapshot`, :mod:`.reference` — the draw function into an offscreen
  from a camera object, and Blender's Workbench render to compare it with
  (tests, demo, user-guide pictures).

Only :mod:`.draw`'s callback, the draw modules and :mod:`.upload` touch
``gpu``, and only while drawing: registering adds a draw handler and app
handlers, nothing that needs a GPU context, so registration works in
background mode.
"""
