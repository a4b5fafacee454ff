"""ADF authoring and GPU preview for Blender.

This package is both the Blender extension (``register``/``unregister`` pull
in the bpy glue lazily, so nothing here imports bpy) and a plain Python
library with a command line (``python -m adf_addon``).
"""
