"""Marks on background cases, read from the source by the harness (``blender_testing.case_functions``).

``@draws``: the case draws with ``gpu``. On a Blender with more than one GPU
backend in the matrix (5.3: Vulkan, and OpenGL through ``5.3-opengl``) such a
case runs once per backend; the harness fails a case that draws unmarked, or
is marked and draws nothing, so the list cannot drift.

``@heavy``: the case spends tens of seconds in the core (builds at level 8 and
up, a million triangles, fuzzing), which runs the same on every Blender. A run
with ``skips_heavy`` (5.0: the Python and zip of 4.5, the 5.x API of 5.2)
leaves it out; 4.5, 5.2 and 5.3 run it.
"""


def draws(fn):
    """Mark ``fn`` as a case that draws (runs on every GPU backend of its Blender)."""
    fn.draws = True
    return fn


def heavy(fn):
    """Mark ``fn`` as a case that spends its time in the core (left out of runs with ``skips_heavy``)."""
    fn.heavy = True
    return fn
