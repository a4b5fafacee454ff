"""Variants of the sphere tracer's hit test, for the cracks study (seed 4.4.1).

The project's tracer (``shaders/trace.frag.glsl``) hits when ``|d - c| < eps``
*or* when a sign change along the ray is pinned within eps (the bracket). The
bracket is itself a crack remedy: at a C0 crack between leaves of different
levels the ray sees ``d - c > eps`` on one side of the face and ``< -eps`` on
the other, and without the bracket it bounces between them until the cap.
To measure the cracks, and the remedies the seed proposes, the study also
traces with the tracer as it would be without that rule.

Like ``benchmarks/tradeoff/dense.py`` this swaps a shader body through the
search path: :func:`search_path` writes an edited copy of ``trace.frag.glsl``
into a fresh temporary folder searched before ``shaders/``. The edit is a
literal replacement that must match, so a change of the shader fails loudly
instead of silently measuring the original.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

#: variant -> (text in trace.frag.glsl, replacement); "bracket" is the shader unchanged.
EDITS = {
    "bracket": None,
    # |d - c| < eps only: the ray at a crack oscillates across the face until the cap (a hole in the image).
    "plain": ("bool bracketed = t_pos >= 0.0 && t_neg > t_pos;", "bool bracketed = false;"),
    # Algorithm 4.1's signed test d - c < eps: any sample inside the solid is a hit, where it landed.
    "seed": ("if ((i == 0 && f < 0.0) || abs(f) < eps_u) {", "if (f < eps_u) {"),
}
TRACERS = tuple(EDITS)


def search_path(variant: str) -> list[Path] | None:
    """Shader search path of a tracer variant (None: the repository's shaders, unchanged)."""
    from adf_addon.shading.interface import SHADER_DIR, default_search_path

    edit = EDITS[variant]
    if edit is None:
        return None
    source = (SHADER_DIR / "trace.frag.glsl").read_text(encoding="utf-8")
    old, new = edit
    if source.count(old) != 1:
        raise RuntimeError(f"trace.frag.glsl changed: cannot make the {variant!r} tracer (no single {old!r})")
    folder = Path(tempfile.mkdtemp(prefix=f"adf-tracer-{variant}-"))
    (folder / "trace.frag.glsl").write_text(source.replace(old, new), encoding="utf-8")
    return [folder, *default_search_path()]
