/* Trilinear reconstruction inside one cell, shared by the ADF query and the
 * benchmarks' dense-grid stand-in (benchmarks/tradeoff_dense.py), so both
 * blend corners in the same order and round alike.
 *
 * Corners: lo = corners 0..3 (z = 0), hi = corners 4..7; within each,
 * corner = dx + 2 dy (core.lattice.CORNER_OFFSETS). t: position in the cell,
 * each component in [0, 1].
 */

float trilinear(vec4 lo, vec4 hi, vec3 t)
{
    vec4 z = mix(lo, hi, t.z);          // (x, y) corners 00, 10, 01, 11
    vec2 y = mix(z.xy, z.zw, t.y);
    return mix(y.x, y.y, t.x);
}

// d trilinear / d t (per unit of the cell's edge).
vec3 trilinear_gradient(vec4 lo, vec4 hi, vec3 t)
{
    vec4 z = mix(lo, hi, t.z);
    vec4 dz = hi - lo;
    return vec3(
        mix(z.y - z.x, z.w - z.z, t.y),
        mix(z.z - z.x, z.w - z.y, t.x),
        mix(mix(dz.x, dz.y, t.x), mix(dz.z, dz.w, t.x), t.y));
}
