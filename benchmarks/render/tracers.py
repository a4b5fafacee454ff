"""Tracer variants for the benchmarks: the project's tracer, the sphere march it replaced, and edits of that.

The project's tracer (``shaders/trace.frag.glsl``) marches leaf by leaf: it
skips leaves whose corners all exceed c + eps, solves the first root of the
trilinear cubic inside the others, and where the field jumps across a C0
crack between leaves of different levels (a leaf clear up to its exit, the
next one below c + eps at its entry) it draws the face, the crack's wall.
The tracer it replaced (issue 15), kept as ``sphere_march.frag.glsl`` beside
this file, is the plain sphere march, one sample per iteration: ``sphere``
traces it unchanged (the render benchmark compares steps, frame times and
images against it), and the cracks study (seed 4.4.1) edits it to measure
the cracks as tracers without a crack rule see them:

* ``plain``: hit only when ``|d - c| < eps`` (a ray at a crack oscillates
  across the face until the cap: a hole in the image);
* ``seed``: Algorithm 4.1's signed test ``d - c < eps`` (a sample that lands
  inside is a hit where it landed);
* ``bracket``: the project's tracer (the study's name from before issue 15,
  when the sphere march pinned a sign change, a bracket, to draw the wall).

Like ``benchmarks/tradeoff/dense.py`` this swaps a shader body through the
search path: :func:`search_path` writes the variant as ``trace.frag.glsl``
into a fresh temporary folder searched before ``shaders/``. An edit is a
literal replacement that must match, so a change of the shader fails loudly
instead of silently measuring something else.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

#: The sphere march the project traced with before issue 15.
SPHERE_MARCH = Path(__file__).with_name("sphere_march.frag.glsl")
#: variant -> None (the project's tracer, unchanged) or (text in sphere_march.frag.glsl, replacement).
EDITS = {
    "bracket": None,
    "sphere": ("", ""),
    "plain": ("bool bracketed = t_pos >= 0.0 && t_neg > t_pos;", "bool bracketed = false;"),
    "seed": ("if ((i == 0 && f < 0.0) || abs(f) < eps_u) {", "if (f < eps_u) {"),
}
#: The cracks study's tracers.
TRACERS = ("plain", "seed", "bracket")
#: Every sphere-march variant steps plainly, as the sphere march ran by default before issue 15: the project's
#: tracer now over-relaxes by default (``TraceSettings.relax``), which the reference must not pick up.
PLAIN_STEPS = ("float omega = params.relax != 0 ? params.omega : 1.0;",
               "float omega = 1.0; /* plain steps, as before issue 15 (benchmarks/render/tracers.py) */")


def search_path(variant: str) -> list[Path] | None:
    """Shader search path of a tracer variant (None: the repository's shaders, unchanged)."""
    from adf_addon.shading.interface import default_search_path

    edit = EDITS[variant]
    if edit is None:
        return None
    source = SPHERE_MARCH.read_text(encoding="utf-8")
    for old, new in (edit, PLAIN_STEPS):
        if old:
            if source.count(old) != 1:
                raise RuntimeError(
                    f"{SPHERE_MARCH.name} changed: cannot make the {variant!r} tracer (no single {old!r})")
            source = source.replace(old, new)
    folder = Path(tempfile.mkdtemp(prefix=f"adf-tracer-{variant}-"))
    (folder / "trace.frag.glsl").write_text(source, encoding="utf-8")
    return [folder, *default_search_path()]
