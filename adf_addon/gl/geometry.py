"""Vertex data shared by the programs: the unit-cube box proxy and a full-target quad."""

from __future__ import annotations

import numpy as np

#: (8, 3) float32 corners of the unit cube, corner index = x + 2y + 4z.
CUBE_CORNERS = np.array([[i & 1, (i >> 1) & 1, (i >> 2) & 1] for i in range(8)], dtype=np.float32)
#: (36,) int32 triangle indices, counter-clockwise seen from outside the cube.
CUBE_TRIANGLES = np.array(
    [
        0, 2, 3, 0, 3, 1,  # z = 0 (outward -z)
        4, 5, 7, 4, 7, 6,  # z = 1
        0, 1, 5, 0, 5, 4,  # y = 0
        2, 6, 7, 2, 7, 3,  # y = 1
        0, 4, 6, 0, 6, 2,  # x = 0
        1, 3, 7, 1, 7, 5,  # x = 1
    ],
    dtype=np.int32,
)
#: (4, 2) float32 NDC corners of a full-target triangle strip.
QUAD_STRIP = np.array([[-1, -1], [1, -1], [-1, 1], [1, 1]], dtype=np.float32)


def cube_vao(ctx, program):
    """A VAO drawing the unit cube's 12 triangles with vertex input ``pos``."""
    vbo = ctx.buffer(CUBE_CORNERS.tobytes())
    ibo = ctx.buffer(CUBE_TRIANGLES.tobytes())
    return ctx.vertex_array(program, [(vbo, "3f", "pos")], index_buffer=ibo, index_element_size=4)


def quad_vao(ctx, program):
    """A VAO drawing a full-target triangle strip with vertex input ``pos`` (vec2)."""
    vbo = ctx.buffer(QUAD_STRIP.tobytes())
    return ctx.vertex_array(program, [(vbo, "2f", "pos")])
