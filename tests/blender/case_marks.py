"""Marks on background cases, read from the source by the harness (``blender_testing.case_functions``).

``@draws``: the case draws with ``gpu``. On a Blender with more than one GPU
backend in the matrix (5.3: Vulkan, and OpenGL through ``5.3-opengl``) such a
case runs once per backend; the harness fails a case that draws unmarked, or
is marked and draws nothing, so the list cannot drift.
"""


def draws(fn):
    """Mark ``fn`` as a case that draws (runs on every GPU backend of its Blender)."""
    fn.draws = True
    return fn
