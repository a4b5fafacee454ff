"""The Octree view's lines: the edges of the leaves the iso-surface passes through, coloured by level.

Drawn with the ``octree_wire`` program (seed Fig. 4.1a) over the shaded ADF
and depth-tested against it, so the cells lie on the surface and show how
the octree adapts to it. The whole octree would be useless in 3D: the big
empty cells around the object cover everything (a level-8 Suzanne has
249,000 leaves, 93% of them off the surface). A leaf is crossed when its
corner values minus the iso-value do not all have the same sign — the same
test the tracer's trilinear interpolant would pass.

The lines come from :func:`adf_addon.shading.wire_geometry.octree_edges`,
are made by the first draw that shows them (again when the iso-value
changes) and are kept in the mesh's cache entry; they count against the GPU
memory budget like the textures.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from ...shading import camera as cam
from ...shading.wire_geometry import octree_edges
from .. import store
from .trace_draw import column_major

#: Bytes of one line vertex: vec3 position + float level.
VERTEX_BYTES = 16


def surface_edges(adf, iso: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """``(positions, levels)`` of the edges of the leaves the level set ``d = iso`` crosses (u space)."""
    values = adf.leaf_corner_values() - np.float32(iso)
    crossed = (values.min(axis=1) <= 0.0) & (values.max(axis=1) >= 0.0)
    # octree_edges only reads these three attributes: hand it the crossed leaves alone.
    leaves = SimpleNamespace(leaf_level=adf.leaf_level[crossed], leaf_coord=adf.leaf_coord[crossed],
                             max_level=adf.max_level)
    return octree_edges(leaves)


def wire_batch(cache, entry, mesh, shader, budget_bytes: float, iso: float):
    """The entry's line batch for ``iso``, made on first use; None (with a panel note) when over budget."""
    if entry.wire is not None and entry.wire[0] == iso:
        return entry.wire[1]
    from gpu_extras.batch import batch_for_shader

    if entry.wire is not None:  # another iso-value: its lines go first
        entry.bytes -= entry.wire[2]
        entry.wire = None
    adf = store.load_adf(mesh, copy=False)  # views of the ID properties: used right here only
    positions, levels = surface_edges(adf, iso)
    nbytes = len(positions) * VERTEX_BYTES
    if not cache.fits(nbytes, budget_bytes):
        cache.note(entry, f"octree wire needs {nbytes / 2**20:.1f} MiB more than the GPU budget allows")
        return None
    entry.wire = (iso, batch_for_shader(shader, "LINES", {"pos": positions, "level": levels}), nbytes)
    entry.bytes += nbytes
    return entry.wire[1]


def draw_wire(program, batch, entry, camera: cam.Camera) -> None:
    """Draw the octree lines of ``entry`` seen by the object-space ``camera`` into the bound framebuffer."""
    _iface, shader = program
    shader.bind()
    shader.uniform_float("u_to_clip", column_major(cam.u_to_clip(camera, entry.origin, entry.size)))
    batch.draw(shader)
