"""Live mode: a mesh's ADF follows its edits by itself (``Mesh.adf_build.live``), debounced, in the background.

:mod:`.session` holds the per-mesh state and the worker jobs (no bpy); :mod:`.handlers` is the bpy glue
(depsgraph, frame-change and undo handlers that mark meshes as changed, and the timer that starts jobs
and writes their results).
"""
