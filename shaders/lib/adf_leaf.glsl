/* What the tracer knows about the leaf a ray is in, without touching a
 * texture: its cell (from u and the leaf's level, the same floor and clamp as
 * adf_local), the ray's span through that cell, and the trilinear field of the
 * cell's 8 corners along the ray, which is a cubic in the ray parameter.
 *
 * Corners: lo = corners 0..3 (z = 0), hi = corners 4..7; within each,
 * corner = dx + 2 dy (as lib/trilinear.glsl).
 */

/* Integer cell of u at `level`: floor(u * 2^level), clamped so u = 1 lands in
 * the last cell. Equal to adf_fine_cell(u) >> (max level - level), because
 * scaling by a power of two is exact in float32. */
ivec3 adf_leaf_cell(vec3 u, int level)
{
    int n = 1 << level;
    return min(ivec3(floor(clamp(u, 0.0, 1.0) * float(n))), ivec3(n - 1));
}

/* Ray parameters (t_in, t_out) where ro + t rd enters and leaves the box
 * [lo, lo + edge]^3; inv_rd = 1 / rd with zero components made tiny. */
vec2 adf_cell_span(vec3 ro, vec3 inv_rd, vec3 lo, float edge)
{
    vec3 ta = (lo - ro) * inv_rd;
    vec3 tb = (lo + vec3(edge) - ro) * inv_rd;
    vec3 t_lo = min(ta, tb);
    vec3 t_hi = max(ta, tb);
    return vec2(max(max(t_lo.x, t_lo.y), t_lo.z), min(min(t_hi.x, t_hi.y), t_hi.z));
}

/* Coefficients (c0, c1, c2, c3) of the trilinear of (lo, hi) along the cell
 * coordinates ta + s (tb - ta), s in [0, 1]: value = c0 + c1 s + c2 s^2 + c3 s^3.
 * Mixes z, then y, then x, as trilinear() does, one polynomial degree per axis. */
vec4 adf_leaf_cubic(vec4 lo, vec4 hi, vec3 ta, vec3 tb)
{
    vec3 d = tb - ta;
    vec4 za = mix(lo, hi, ta.z);            /* (x, y) corners 00, 10, 01, 11 at s = 0 ... */
    vec4 zb = (hi - lo) * d.z;              /* ... and their slope in s */
    vec2 p = za.xy + (za.zw - za.xy) * ta.y;  /* y mixed: components x = 0, x = 1; constant ... */
    vec2 q = zb.xy + (zb.zw - zb.xy) * ta.y + (za.zw - za.xy) * d.y;  /* ... linear ... */
    vec2 r = (zb.zw - zb.xy) * d.y;         /* ... and quadratic terms */
    return vec4(p.x + (p.y - p.x) * ta.x,
                q.x + (q.y - q.x) * ta.x + (p.y - p.x) * d.x,
                r.x + (r.y - r.x) * ta.x + (q.y - q.x) * d.x,
                (r.y - r.x) * d.x);
}

float adf_cubic_value(vec4 c, float s)
{
    return ((c.w * s + c.z) * s + c.y) * s + c.x;
}

/* Root of the cubic in [lo, hi], where it is monotone with c(lo) > 0 >= c(hi),
 * to |value| <= tol: Newton steps kept inside the shrinking bracket (bisection
 * where Newton would leave it). A leaf's span can be hundreds of tolerances
 * long, so a fixed handful of steps is not enough near a grazing tangent. */
float adf_cubic_refine(vec4 c, float lo, float hi, float g_lo, float g_hi, float tol)
{
    float x = lo + (hi - lo) * g_lo / (g_lo - g_hi); /* regula falsi start */
    for (int j = 0; j < 24; ++j) {
        float g = adf_cubic_value(c, x);
        if (abs(g) <= tol) {
            break;
        }
        if (g > 0.0) {
            lo = x;
        }
        else {
            hi = x;
        }
        float dg = (3.0 * c.w * x + 2.0 * c.z) * x + c.y;
        float xn = dg != 0.0 ? x - g / dg : 0.5 * (lo + hi);
        x = (xn > lo && xn < hi) ? xn : 0.5 * (lo + hi);
    }
    return x;
}

/* The first s in [0, 1] where the cubic reaches 0 (to |value| <= tol), given
 * c(0) > 0; -1 if it stays positive. The cubic's critical points split [0, 1] into at most three
 * monotone pieces; the first piece that ends at or below 0 holds the first
 * root, so no root is missed however the ray grazes the surface. */
float adf_cubic_first_root(vec4 c, float tol)
{
    float a = 3.0 * c.w;
    float b = 2.0 * c.z;
    float k = c.y;
    float scale = abs(a) + abs(b) + abs(k);
    float r1 = 2.0; /* critical points, 2.0 where there are none */
    float r2 = 2.0;
    if (abs(a) > 1e-6 * scale) {
        float disc = b * b - 4.0 * a * k;
        if (disc >= 0.0) {
            float q = -0.5 * (b + (b >= 0.0 ? 1.0 : -1.0) * sqrt(disc)); /* stable quadratic roots */
            float x1 = q / a;
            float x2 = q != 0.0 ? k / q : x1;
            r1 = min(x1, x2);
            r2 = max(x1, x2);
        }
    }
    else if (abs(b) > 1e-6 * scale) {
        r1 = -k / b;
    }
    float lo = 0.0;
    float g_lo = c.x;
    for (int piece = 0; piece < 3; ++piece) {
        float hi = piece == 0 ? r1 : (piece == 1 ? r2 : 1.0);
        if (!(hi > lo)) {
            continue; /* a critical point outside (0, 1] or already passed (or NaN) */
        }
        hi = min(hi, 1.0);
        float g_hi = adf_cubic_value(c, hi);
        if (g_hi <= 0.0) {
            return adf_cubic_refine(c, lo, hi, g_lo, g_hi, tol);
        }
        lo = hi;
        g_lo = g_hi;
        if (lo >= 1.0) {
            break;
        }
    }
    return -1.0;
}

/* How far past the exit point pb the ray is clear by spheres, in u: at least
 * `exit_radius` (the sphere step at pb), further where the sphere of one of the
 * leaf's corners (radius_lo / radius_hi, u, the caller's step_scale * (v - c) / size)
 * reaches along the ray from a point it shares with the clear part up to pb.
 * A corner's sample is the distance at that corner, so its sphere is as safe
 * as a sphere step taken there; on a large leaf it can reach almost a leaf
 * further than the exit's. */
float adf_clear_reach(vec4 radius_lo, vec4 radius_hi, vec3 cell_lo, float edge, vec3 pb, vec3 rd,
                      float exit_radius)
{
    float reach = exit_radius;
    vec3 w0 = cell_lo - pb; /* corner 0 seen from the exit point */
    for (int k = 0; k < 8; ++k) {
        float r = k < 4 ? radius_lo[k] : radius_hi[k - 4];
        vec3 w = w0 + edge * vec3(float(k & 1), float((k >> 1) & 1), float(k >> 2));
        float along = dot(w, rd);
        float half_chord2 = r * r - (dot(w, w) - along * along);
        if (r > 0.0 && half_chord2 > 0.0) {
            float half_chord = sqrt(half_chord2);
            if (along - half_chord <= 0.0) { /* the sphere touches the clear part of the ray */
                reach = max(reach, along + half_chord);
            }
        }
    }
    return reach;
}

/* A sheet leaf's field at t: min(trilinear(v), |trilinear(x)| - T), with (lo, hi) its corners v and
 * (x_lo, x_hi) their sigma (v + T) from adf_sheet_corners (lib/adf_query.glsl). */
float adf_sheet_value(vec4 lo, vec4 hi, vec4 x_lo, vec4 x_hi, vec3 t)
{
    return min(trilinear(lo, hi, t), abs(trilinear(x_lo, x_hi, t)) - adf_sheet_half);
}

/* The first s in [0, 1] where a sheet leaf's field reaches `threshold` along ta -> tb (-1 if it
 * stays above), given that it is above at s = 0: the earlier first root of its two terms. x is
 * continuous, so the ray reaches the shell |x| <= T + threshold on the side where it starts: one
 * first-root solve of the cubic +-x - T - threshold; the plain term is solved only where a corner
 * is at or below the threshold (elsewhere it cannot reach it). `g_b`: the field minus threshold at s = 1. */
float adf_sheet_first_root(vec4 lo, vec4 hi, vec4 x_lo, vec4 x_hi, vec3 ta, vec3 tb, float threshold,
                           float tol, out float g_b)
{
    vec4 c = adf_leaf_cubic(x_lo, x_hi, ta, tb);
    vec4 p = adf_leaf_cubic(lo, hi, ta, tb);
    g_b = min(adf_cubic_value(p, 1.0), abs(adf_cubic_value(c, 1.0)) - adf_sheet_half) - threshold;
    c *= c.x < 0.0 ? -1.0 : 1.0;
    c.x -= adf_sheet_half + threshold;
    float s = adf_cubic_first_root(c, tol);
    vec4 m = min(lo, hi);
    if (min(min(m.x, m.y), min(m.z, m.w)) <= threshold) {
        p.x -= threshold;
        float s_plain = adf_cubic_first_root(p, tol);
        s = s_plain >= 0.0 && (s < 0.0 || s_plain < s) ? s_plain : s;
    }
    return s;
}

/* The cubic c over [s0, 1] reparametrised to u in [0, 1] (s = s0 + u (1 - s0)). */
vec4 adf_cubic_shift(vec4 c, float s0)
{
    float k = 1.0 - s0;
    return vec4(adf_cubic_value(c, s0),
                k * (c.y + s0 * (2.0 * c.z + 3.0 * c.w * s0)),
                k * k * (c.z + 3.0 * c.w * s0),
                k * k * k * c.w);
}

#if ADF_SHEETS /* rim leaves: with the sheet path only (lib/adf_query.glsl defines their helpers there) */
/* A rim leaf's field at t: min(trilinear(v), sqrt(x^2 + max(e, 0)^2) - T), with
 * (x_lo, x_hi) its corners' signed distances to the sheet's plane and e = max(e1, e2) (min if concave) of
 * (e_lo, e_hi), (f_lo, f_hi), their in-plane distances to the outline's lines (adf_rim_corners, lib/adf_query.glsl). */
float adf_rim_value(vec4 lo, vec4 hi, vec4 x_lo, vec4 x_hi, vec4 e_lo, vec4 e_hi, vec4 f_lo, vec4 f_hi, int code, vec3 t)
{
    float e = adf_rim_outline(trilinear(e_lo, e_hi, t), trilinear(f_lo, f_hi, t), code);
    return min(trilinear(lo, hi, t), adf_rim_field(trilinear(x_lo, x_hi, t), e));
}

/* The first s >= at where the cubic c reaches `level` from above (c(at) > level), -1 if it does not by s = 1. */
float adf_cubic_first_below(vec4 c, float at, float level, float tol)
{
    vec4 a = adf_cubic_shift(c, at);
    a.x -= level;
    float u = adf_cubic_first_root(a, tol);
    return u < 0.0 ? -1.0 : at + u * (1.0 - at);
}

/* The first s >= at where the outline channel max(e1, e2) (min if concave) is at or below `level`; -1 if none. */
float adf_outline_first_below(vec4 ce, vec4 cf, bool concave, float at, float level, float tol)
{
    float a = adf_cubic_value(ce, at) - level;
    float b = adf_cubic_value(cf, at) - level;
    if (concave) {
        if (a <= 0.0 || b <= 0.0) {
            return at;
        }
        float sa = adf_cubic_first_below(ce, at, level, tol);
        float sb = adf_cubic_first_below(cf, at, level, tol);
        return sa < 0.0 ? sb : (sb < 0.0 ? sa : min(sa, sb));
    }
    for (int k = 0; k < 4; ++k) { /* both at or below at once */
        if (a > 0.0) {
            at = adf_cubic_first_below(ce, at, level, tol);
        }
        else if (b > 0.0) {
            at = adf_cubic_first_below(cf, at, level, tol);
        }
        else {
            return at;
        }
        if (at < 0.0) {
            return -1.0;
        }
        a = adf_cubic_value(ce, at) - level - tol;
        b = adf_cubic_value(cf, at) - level - tol;
    }
    return (a <= 0.0 && b <= 0.0) ? at : -1.0;
}

/* The first s in [0, 1] where a ray along ta -> tb reaches a rim leaf's surface (-1 if it does not), given
 * that it is outside at s = 0: the slab |x| <= `slab` cut at e <= `threshold` (the tracer's choice of slab,
 * trace.frag.glsl: T + threshold, the shell term's level set but for its round edge beyond the outline,
 * where a closed part reaches the leaf; the sheet itself offset by iso where none does). The ray enters the
 * slab (x keeps its sign until it does), is a hit there if e <= threshold, else a hit where e falls to it
 * while still in the slab, else it looks for the slab again from there. Where mixed, the plain term as
 * adf_sheet_first_root. `g_b`: the field minus threshold at s = 1. */
float adf_rim_box(float x, float e, float slab, float threshold)
{
    return max(abs(x) - slab, e - threshold);
}

/* adf_rim_box of a rim leaf's interpolated channels at local t. */
float adf_rim_box_at(vec4 x_lo, vec4 x_hi, vec4 e_lo, vec4 e_hi, vec4 f_lo, vec4 f_hi, int code, vec3 t, float slab,
                     float threshold)
{
    float e = adf_rim_outline(trilinear(e_lo, e_hi, t), trilinear(f_lo, f_hi, t), code);
    return adf_rim_box(trilinear(x_lo, x_hi, t), e, slab, threshold);
}

float adf_rim_first_root(vec4 lo, vec4 hi, vec4 x_lo, vec4 x_hi, vec4 e_lo, vec4 e_hi, vec4 f_lo, vec4 f_hi, int code,
                         vec3 ta, vec3 tb, float threshold, float slab, float tol, out float g_b)
{
    vec4 cx = adf_leaf_cubic(x_lo, x_hi, ta, tb);
    vec4 ce = adf_leaf_cubic(e_lo, e_hi, ta, tb);
    vec4 cf = adf_leaf_cubic(f_lo, f_hi, ta, tb);
    vec4 p = adf_leaf_cubic(lo, hi, ta, tb);
    bool mixed = adf_rim_mixed(code);
    bool concave = ((code - ADF_RIM_CODE) & 2) != 0;
    float e_b = adf_rim_outline(adf_cubic_value(ce, 1.0), adf_cubic_value(cf, 1.0), code);
    g_b = min(adf_cubic_value(p, 1.0), adf_rim_field(adf_cubic_value(cx, 1.0), e_b)) - threshold;
    float reach = slab;
    float s = -1.0;
    float at = 0.0;
    for (int k = 0; k < 4 && reach >= 0.0; ++k) {
        vec4 a = adf_cubic_shift(cx, at);
        if (abs(a.x) > reach) {
            a *= a.x < 0.0 ? -1.0 : 1.0;
            a.x -= reach;
            float u = adf_cubic_first_root(a, tol);
            if (u < 0.0) {
                break; /* never in the slab again */
            }
            at += u * (1.0 - at);
        }
        float s_e = adf_outline_first_below(ce, cf, concave, at, threshold, tol);
        if (s_e < 0.0) {
            break; /* beyond the outline for the rest of the leaf */
        }
        if (s_e == at || abs(adf_cubic_value(cx, s_e)) <= reach + tol) {
            s = s_e; /* in the slab within the outline, or reaching the outline inside the slab: the rim's end */
            break;
        }
        at = s_e; /* within the outline outside the slab: look for the slab from there */
    }
    vec4 m = min(lo, hi);
    if (mixed && min(min(m.x, m.y), min(m.z, m.w)) <= threshold) {
        p.x -= threshold;
        float s_plain = adf_cubic_first_root(p, tol);
        s = s_plain >= 0.0 && (s < 0.0 || s_plain < s) ? s_plain : s;
    }
    return s;
}
#endif
