/* The project's tracer before issue 15, kept for the benchmarks (benchmarks/render/tracers.py):
 * the plain sphere march, one sample per iteration. shaders/trace.frag.glsl
 * replaced it with the leaf-aware march; the render benchmark traces both to
 * compare steps, frame times and images, the cracks study edits this one.
 *
 * Sphere tracing of an ADF iso-surface: Algorithm 4.1 of the seed chapter.
 *
 * Everything is in the ADF's u space (its cube is [0,1]^3); adf_distance
 * returns mesh units, so distances are divided by adf_size. The ray comes
 * from unprojecting the fragment's NDC point onto the near and far planes
 * with params.clip_to_u, which serves perspective and orthographic cameras
 * alike and starts rays at the near plane when the camera is inside the box.
 *
 * March: t += step_scale * (d - c), with d the reconstructed distance and c
 * the iso-value (params.iso). The step is signed, so a ray that overshoots
 * (reconstruction error of a surface ADF) backs out again, as the seed
 * chapter notes signed fields allow; once samples on both sides of the
 * iso-surface exist, steps stay inside that bracket (bisecting when they
 * would leave it). A ray hits when |d - c| < eps or when the bracket is
 * narrower than eps, and dies when it leaves the box (or the far plane) or at
 * params.max_iter.
 *
 * Rays that start inside (d - c < 0 at the first sample: the camera or the
 * box face is inside the iso-surface) are an immediate hit at the entry
 * point: the solid is shown as cut by the near plane / box, one iteration.
 * This is Algorithm 4.1's own signed test (d < eps) applied at entry.
 *
 * Optional over-relaxation (params.relax, Keinert et al. 2014): steps are
 * multiplied by params.omega while consecutive unbounding spheres overlap;
 * when they do not, the ray returns to the plain step and stops relaxing.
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

/* camera_ray: lib/ray.glsl (the program's, before this body). */

/* Slab test against the unit cube: INTERSECT_AABB of Algorithm 4.1. */
bool intersect_unit_box(vec3 origin, vec3 direction, out float t_enter, out float t_exit)
{
  /* Zero components would divide by zero; a tiny same-signed value keeps the slabs finite. */
  vec3 sgn = vec3(greaterThanEqual(direction, vec3(0.0))) * 2.0 - 1.0;
  vec3 inv = 1.0 / (sgn * max(abs(direction), vec3(1e-12)));
  vec3 ta = -origin * inv;
  vec3 tb = (vec3(1.0) - origin) * inv;
  vec3 lo = min(ta, tb);
  vec3 hi = max(ta, tb);
  t_enter = max(max(lo.x, lo.y), lo.z);
  t_exit = min(min(hi.x, hi.y), hi.z);
  return t_exit > max(t_enter, 0.0);
}

void main()
{
  vec3 ro, rd;
  float t_far_plane;
  camera_ray(ro, rd, t_far_plane);
  float t_enter, t_exit;
  if (!intersect_unit_box(ro, rd, t_enter, t_exit)) {
    discard; /* the proxy's fragment grazes the box edge but the exact ray misses it */
  }
  float t0 = max(t_enter, 0.0);
  float t1 = min(t_exit, t_far_plane);

  float inv_size = 1.0 / adf_size;
  float eps_u = max(params.eps * inv_size, EPS_FLOOR_U);
  int level = 1; /* Algorithm 4.1: l <- 1, then every query resumes where the last one stopped */
  int leaf_level = 0;
  int probes = 0;
  int iterations = 0;
  int status = STATUS_CAPPED;
  float t = t0;
  float omega = params.relax != 0 ? params.omega : 1.0;
  float t_prev = t0; /* last accepted sample ... */
  float r_prev = 0.0; /* ... and its safe (scaled) radius, for the over-relaxation test */
  float t_pos = -1.0; /* latest sample outside the iso-surface (f > 0) ... */
  float t_neg = -1.0; /* ... and inside it (f < 0): once both exist the crossing lies between */

  for (int i = 0; i < params.max_iter; ++i) {
    iterations = i + 1;
    vec3 p = clamp(ro + t * rd, 0.0, 1.0);
    float f = (adf_distance(p, level, leaf_level, probes) - params.iso) * inv_size;
    float r = params.step_scale * f;
    if (omega > 1.0 && i > 0 && abs(r) + r_prev < t - t_prev) {
      /* Spheres at t_prev and t do not overlap: the relaxed step may have
       * skipped a surface. Take the plain step from t_prev instead. */
      t = t_prev + r_prev;
      omega = 1.0;
      continue;
    }
    if ((i == 0 && f < 0.0) || abs(f) < eps_u) {
      status = STATUS_HIT;
      break;
    }
    if (f > 0.0) {
      t_pos = t;
    }
    else {
      t_neg = t;
    }
    bool bracketed = t_pos >= 0.0 && t_neg > t_pos;
    if (bracketed && t_neg - t_pos < eps_u) {
      /* The sign change is pinned within eps along the ray: a hit. This also
       * covers the C0 cracks between leaves of different levels, where |d - c|
       * jumps over eps and a plain march would oscillate until the cap. */
      t = 0.5 * (t_pos + t_neg);
      status = STATUS_HIT;
      break;
    }
    t_prev = t;
    r_prev = abs(r);
    float t_next = t + (r > 0.0 ? omega : 1.0) * r;
    if (bracketed && (t_next <= t_pos || t_next >= t_neg)) {
      t_next = 0.5 * (t_pos + t_neg); /* a step that leaves the bracket bisects it instead */
    }
    t = max(t_next, t0); /* backing out of an overshoot never leaves through the entry face */
    if (t > t1) {
      status = STATUS_MISS;
      break;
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
