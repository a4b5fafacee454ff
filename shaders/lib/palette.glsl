/* Colour maps shared by the tracer and the octree wire.
 *
 * palette_level: one fixed colour per octree level 0..12 (Fig. 4.1a/b of the
 * seed chapter colour cells and surfaces by level). Fixed per level, not
 * scaled to the ADF's depth, so the same level always has the same colour.
 * Mirrored in adf_addon/shading/palette.py (a test keeps them equal).
 *
 * palette_iterations: Fig. 4.3's linear ramp, light green at 1 iteration to
 * dark blue at the iteration cap; capped rays use PALETTE_CAPPED.
 */

const vec3 PALETTE_CAPPED = vec3(1.0, 0.0, 0.0);
const vec3 PALETTE_ITER_FIRST = vec3(0.80, 0.95, 0.60);
const vec3 PALETTE_ITER_LAST = vec3(0.03, 0.10, 0.40);

vec3 palette_level(int level)
{
  /* A switch keeps the table free of array constructors, which some GLSL front ends lower poorly. */
  switch (clamp(level, 0, 12)) {
    case 0: return vec3(0.50, 0.50, 0.50);
    case 1: return vec3(0.45, 0.25, 0.65);
    case 2: return vec3(0.20, 0.35, 0.85);
    case 3: return vec3(0.15, 0.65, 0.95);
    case 4: return vec3(0.10, 0.70, 0.60);
    case 5: return vec3(0.30, 0.75, 0.25);
    case 6: return vec3(0.70, 0.85, 0.20);
    case 7: return vec3(0.98, 0.85, 0.20);
    case 8: return vec3(0.98, 0.55, 0.15);
    case 9: return vec3(0.90, 0.20, 0.15);
    case 10: return vec3(0.85, 0.20, 0.60);
    case 11: return vec3(0.98, 0.60, 0.80);
    default: return vec3(0.95, 0.95, 0.95);
  }
}

vec3 palette_iterations(int iterations, int cap)
{
  float t = cap > 1 ? float(iterations - 1) / float(cap - 1) : 0.0;
  return mix(PALETTE_ITER_FIRST, PALETTE_ITER_LAST, clamp(t, 0.0, 1.0));
}
