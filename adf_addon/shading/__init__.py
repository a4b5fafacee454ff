"""Host-independent shading: shader interfaces, preludes, Blender recipes, cameras, tracer settings.

Pure Python + numpy: nothing here imports moderngl or bpy (``blender_info``
imports Blender's ``gpu`` lazily inside the functions that need it), so the
headless renderer (:mod:`adf_addon.gl`) and the Blender viewport glue share it.

* :mod:`.interface` — ``shaders/<name>.program.json`` loaded and validated;
* :mod:`.glsl_scan` — GLSL bodies must declare nothing;
* :mod:`.glsl_prelude` — full moderngl sources (``#version`` + declarations + bodies);
* :mod:`.blender_info` — the ``GPUShaderCreateInfo`` recipe and its application;
* :mod:`.ubo` — std140 packing of uniform blocks;
* :mod:`.camera` — float64 cameras, u-space matrices, box-proxy choice;
* :mod:`.trace_settings` — validated tracer settings and their uniform values;
* :mod:`.palette`, :mod:`.wire_geometry`, :mod:`.png` — colour maps, octree lines, PNG output.
"""
