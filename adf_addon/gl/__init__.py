"""Headless OpenGL (moderngl over EGL): the only package that imports moderngl.

* :mod:`.context` — the shared standalone context;
* :mod:`.programs` — programs compiled from ``shaders/*.program.json``;
* :mod:`.renderer` — sphere-traced ADF images and per-pixel statistics;
* :mod:`.mesh_raster` — the reference rasterisation of the source mesh;
* :mod:`.wire` — the octree wireframe;
* :mod:`.gpu_sample` — GLSL distance/gradient at arbitrary points.

Submodules are imported on use so ``import adf_addon.gl`` costs nothing.
"""
