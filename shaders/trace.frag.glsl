/* Tracing an ADF iso-surface leaf by leaf: Algorithm 4.1 of the seed chapter,
 * using what an ADF knows that a plain distance grid does not.
 *
 * Everything is in the ADF's u space (its cube is [0,1]^3); distances are in
 * mesh units and divided by adf_size for steps. The ray comes from
 * unprojecting the fragment's NDC point onto the near and far planes with
 * params.clip_to_u, which serves perspective and orthographic cameras alike
 * and starts rays at the near plane when the camera is inside the box.
 *
 * One iteration is one query: the leaf holding the sample point, its level
 * and its 8 corners. Inside a leaf the field is trilinear, so
 *  - a leaf whose corners all exceed c + eps (c = params.iso) cannot hold a
 *    hit: the ray is clear up to where it leaves the leaf;
 *  - otherwise the field along the ray is a cubic in t, solved exactly for the
 *    first point where it reaches c + eps (lib/adf_leaf.glsl: the cubic's
 *    critical points split the span into monotone pieces, Newton inside the
 *    first piece that ends at or below c + eps). That point is the hit; a ray
 *    that stays above c + eps is clear up to the leaf's exit.
 * Every leaf the ray visits is analysed from where the verified clear part of
 * the ray (t_clear) ends, so within visited leaves nothing is skipped. From
 * the exit the ray then takes a sphere step, step_scale * (d - c) with d this
 * leaf's field at the exit: step_scale is the safety factor (0.9 for surface
 * ADFs, whose field is only bounded relatively), so leaves jumped over are
 * trusted exactly as far as sphere tracing trusts them.
 *
 * A hit is thus the first point where the reconstructed field comes within
 * eps of c, the plain tracer's |d - c| < eps taken continuously instead of at
 * the samples. A leaf that is at or below c + eps where the clear part ends is
 * a hit there: at the entry point this is Algorithm 4.1's signed test at the
 * first sample (the solid is shown cut by the near plane / box), elsewhere it
 * is a C0 crack between leaves of different levels, whose wall is drawn. When
 * a sphere step lands in a leaf that is below c + eps already at its entry,
 * the crossing lies in the leaves jumped over: they are bisected (t_below is
 * that entry) until a leaf holding the crossing is found or the bracket is
 * narrower than eps. A ray dies when it leaves the box (or the far plane) or
 * at params.max_iter.
 *
 * A sheet leaf (corners on both sides of a sheet, lib/adf_query.glsl) is never skipped by the
 * corner bound: its field min(plain, |x| - T) dips between its corners; its first root is the
 * earlier of the two terms' (lib/adf_leaf.glsl). A rim leaf (it holds a sheet's end, core/rims.py) likewise:
 * min(plain, sqrt(x^2 + max(e, 0)^2) - T) with e = max(e1, e2) (min at a concave vertex); where a closed part
 * reaches it, its surface is found in the slab |x| <= T + threshold cut at e <= threshold, and elsewhere the
 * tracer draws the sheet itself (below).
 *
 * Optional over-relaxation (params.relax, Keinert et al. 2014): the step from
 * the exit is multiplied by params.omega; when the next leaf's entry lies
 * beyond what the two spheres (at the exit and at that entry) cover, the ray
 * goes back to the plain step and stops relaxing.
 */

const int STATUS_HIT = 1;
const int STATUS_MISS = 2;
const int STATUS_CAPPED = 3;

const int VIEW_SHADED = 0;
const int VIEW_ITERATIONS = 1;
const int VIEW_LEVELS = 2;
const int VIEW_NORMALS = 3;

/* The smallest eps a float32 march in [0,1]^3 can resolve (a few ulps of 1.0):
 * below it |d - c| stalls above eps and every ray would run into the cap. */
const float EPS_FLOOR_U = 4.0e-7;

void main()
{
  vec3 ro, rd;
  float t0, t1;
  tracer_ray(ro, rd, t0, t1); /* lib/ray.glsl */

  float inv_size = 1.0 / adf_size;
  float eps_u = max(params.eps * inv_size, EPS_FLOOR_U);
  float threshold = params.iso + eps_u * adf_size; /* mesh units: a hit is where the field reaches it */
  vec3 sgn = vec3(greaterThanEqual(rd, vec3(0.0))) * 2.0 - 1.0;
  vec3 inv_rd = 1.0 / (sgn * max(abs(rd), vec3(1e-12)));
  int level = 1; /* Algorithm 4.1: l <- 1, then every query resumes where the last one stopped */
  int leaf_level = 0;
  int probes = 0;
  int iterations = 0;
  int status = STATUS_CAPPED;
  float t = t0;
  float omega = params.relax != 0 ? params.omega : 1.0;
  float t_clear = t0;  /* [t0, t_clear] holds no hit ... */
  float r_clear = 0.0; /* ... and the sphere step from t_clear (u), for the over-relaxation test */
  float t_below = -1.0; /* a leaf entry at or below c + eps beyond t_clear (-1: none known) */

  for (int i = 0; i < params.max_iter; ++i) {
    if (t >= t1) {
      /* A jump past the box exit or the far plane: the spheres cover the rest of the ray. */
      t = t1;
      status = STATUS_MISS;
      break;
    }
    iterations = i + 1;
    vec3 p = clamp(ro + t * rd, 0.0, 1.0);
    vec4 lo, hi;
    int leaf = adf_leaf_at(p, level, probes, lo, hi);
    leaf_level = level;
    int sheet = 0; /* a sheet leaf: its field is min(plain, |x| - T); a rim leaf (>= ADF_RIM_CODE): lib/adf_query.glsl */
    vec4 sheet_lo = lo; /* a sheet leaf's x; a rim leaf's x ... */
    vec4 sheet_hi = hi;
    vec4 rim_lo = lo; /* ... its e1 ... */
    vec4 rim_hi = hi;
    vec4 rim2_lo = lo; /* ... and its e2 */
    vec4 rim2_hi = hi;
#if ADF_SHEETS /* compiled in only for an ADF with sheet or rim leaves (shading.interface.sheets_variant) */
    if (adf_sheet_split >= 0) {
      sheet = adf_sheet_mask(leaf);
      if (sheet >= ADF_RIM_CODE) {
        adf_rim_corners(sheet, sheet_lo, sheet_hi, rim_lo, rim_hi, rim2_lo, rim2_hi);
      }
      else {
        adf_sheet_corners(sheet, sheet_lo, sheet_hi);
      }
    }
#endif
    float cells = float(1 << level);
    vec3 cell = vec3(adf_leaf_cell(p, level));
    vec2 span = adf_cell_span(ro, inv_rd, cell / cells, 1.0 / cells);
    float t_end = t_below >= 0.0 ? t_below : t1;
    float a = max(span.x, t_clear);
    float b = max(min(span.y, t_end), a);
    vec3 ta = (ro + a * rd) * cells - cell;
    vec3 tb = (ro + b * rd) * cells - cell;
    bool jumped = span.x > t_clear; /* leaves between t_clear and this one were jumped over */
    /* A rim leaf's surface is solved for, not marched to. Where only its sheet is (not mixed), the tracer
     * draws the sheet itself, offset by iso: the slab |x| <= max(iso, 0) cut at e <= iso, to 1% of eps. The
     * shell's half thickness T and the hit tolerance eps exist for a marched zero-thickness sheet; here they
     * would widen the outline by T + eps, which a grazing view of a thin strip shows (core/rims.py). */
    bool rim_pure = false;
    float th = threshold;
    float slab = 0.0;
    float g_a = trilinear(lo, hi, ta) - threshold;
#if ADF_SHEETS /* the rim code lives in the sheet path (a drop-in query library without it still compiles) */
    rim_pure = sheet >= ADF_RIM_CODE && !adf_rim_mixed(sheet);
    th = rim_pure ? params.iso + 0.01 * eps_u * adf_size : threshold;
    slab = rim_pure ? max(params.iso, 0.0) + 0.01 * eps_u * adf_size : adf_sheet_half + threshold;
    if (rim_pure) { /* within the solve's tolerance of the sheet at the entry: a hit */
      g_a = adf_rim_box_at(sheet_lo, sheet_hi, rim_lo, rim_hi, rim2_lo, rim2_hi, sheet, ta, slab, th)
            - 0.01 * eps_u * adf_size;
    }
    else if (sheet >= ADF_RIM_CODE) {
      g_a = adf_rim_value(lo, hi, sheet_lo, sheet_hi, rim_lo, rim_hi, rim2_lo, rim2_hi, sheet, ta) - threshold;
    }
    else
#endif
    if (sheet != 0) {
      g_a = adf_sheet_value(lo, hi, sheet_lo, sheet_hi, ta) - threshold;
    }
    if (jumped && omega > 1.0 && g_a > 0.0
        && span.x - t_clear > r_clear + params.step_scale * (g_a + eps_u * adf_size) * inv_size) {
      /* The relaxed step left a gap no sphere covers: take the plain step instead. */
      omega = 1.0;
      t = t_clear + r_clear;
      continue;
    }
    if (g_a <= 0.0) {
      if (!jumped) {
        t = a; /* the field reaches c + eps where the clear part ends: entry, or a crack's wall */
        status = STATUS_HIT;
        break;
      }
      t_below = a; /* the crossing lies in the leaves jumped over: bisect them */
      if (t_below - t_clear < eps_u) {
        t = 0.5 * (t_clear + t_below);
        status = STATUS_HIT;
        break;
      }
      t = 0.5 * (t_clear + t_below);
      continue;
    }
    float g_b;
    vec4 corner_min = min(lo, hi);
    if (sheet != 0) {
      float s;
#if ADF_SHEETS
      if (sheet >= ADF_RIM_CODE) {
        s = adf_rim_first_root(lo, hi, sheet_lo, sheet_hi, rim_lo, rim_hi, rim2_lo, rim2_hi, sheet, ta, tb, th, slab,
                               0.01 * eps_u * adf_size, g_b);
      }
      else
#endif
      {
        s = adf_sheet_first_root(lo, hi, sheet_lo, sheet_hi, ta, tb, threshold, 0.01 * eps_u * adf_size, g_b);
      }
#if ADF_SHEETS
      if (rim_pure) {
        /* The step from b: the box is a distance bound to the drawn sheet (x and e are distances), which lies
         * inside the shell: the shell's own value is negative all around the sheet and would stall the ray.
         * Within the solve's tolerance of the sheet where the leaf ends, that is the hit (a smaller step
         * could not leave the leaf's face). */
        float box_b = adf_rim_box_at(sheet_lo, sheet_hi, rim_lo, rim_hi, rim2_lo, rim2_hi, sheet, tb, slab, th);
        s = s < 0.0 && box_b <= 0.01 * eps_u * adf_size ? 1.0 : s;
        g_b = box_b - eps_u * adf_size;
      }
#endif
      if (s >= 0.0) {
        t = a + s * (b - a);
        status = STATUS_HIT;
        break;
      }
    }
    else if (min(min(corner_min.x, corner_min.y), min(corner_min.z, corner_min.w)) > threshold) {
      g_b = trilinear(lo, hi, tb) - threshold; /* every corner above c + eps: nothing in this leaf */
    }
    else {
      vec4 c = adf_leaf_cubic(lo, hi, ta, tb);
      c.x -= threshold;
      float s = adf_cubic_first_root(c, 0.01 * eps_u * adf_size); /* the hit to 1% of eps */
      if (s >= 0.0) {
        t = a + s * (b - a);
        status = STATUS_HIT;
        break;
      }
      g_b = adf_cubic_value(c, 1.0);
    }
    /* Clear up to b. */
    t_clear = b;
    if (t_below >= 0.0 && b >= t_below) {
      t = t_below; /* this leaf is clear up to a leaf that is below c + eps at its entry: a crack's wall */
      status = STATUS_HIT;
      break;
    }
    if (b >= t1) {
      t = b;
      status = STATUS_MISS;
      break;
    }
    float to_radius = params.step_scale * inv_size; /* field minus c (mesh units) -> safe sphere radius (u) */
    r_clear = adf_clear_reach((lo - params.iso) * to_radius, (hi - params.iso) * to_radius, cell / cells,
                              1.0 / cells, ro + b * rd, rd, (g_b + eps_u * adf_size) * to_radius);
    t = b + omega * r_clear;
    if (t_below >= 0.0 && t >= t_below) {
      if (t_below - t_clear < eps_u) {
        t = 0.5 * (t_clear + t_below);
        status = STATUS_HIT;
        break;
      }
      t = 0.5 * (t_clear + t_below); /* a step out of the bracket bisects it instead */
    }
  }

  vec3 p_hit = ro + t * rd;
  vec4 clip = params.u_to_clip * vec4(p_hit, 1.0);
  float depth = clamp(0.5 * (clip.z / clip.w) + 0.5, 0.0, 1.0);
  bool drawn = status == STATUS_HIT || (status == STATUS_CAPPED && params.view_mode == VIEW_ITERATIONS);
  if (!drawn) {
    tracer_miss(p_hit, iterations, probes, status); /* lib/miss.glsl */
    return;
  }

  vec3 color;
  vec3 n = vec3(0.0);
  if (params.view_mode == VIEW_ITERATIONS) {
    /* Fig. 4.3: a linear colour function of the iteration count, no shading. */
    color = status == STATUS_CAPPED ? PALETTE_CAPPED : palette_iterations(iterations, params.max_iter);
  }
  else {
    vec3 pc = clamp(p_hit, 0.0, 1.0);
    n = adf_normal(pc, params.normal_mode == 1, level, probes); /* one query for either mode */
    float len = length(n);
    n = len > 1e-20 ? n / len : -rd; /* flat field (e.g. far from a surface ADF's surface): face the eye */
    if (params.view_mode == VIEW_NORMALS) {
      color = n * 0.5 + 0.5;
    }
    else if (params.view_mode == VIEW_LEVELS) {
      color = phong_shade(palette_level(leaf_level), n, -rd);
    }
    else {
      color = phong_shade(vec3(0.80, 0.78, 0.74), n, -rd);
    }
  }
  frag_color = vec4(color, 1.0);
  frag_stats = vec4(float(iterations), float(probes), depth, float(status));
  frag_hit = vec4(p_hit, float(leaf_level));
  gl_FragDepth = depth;
}
