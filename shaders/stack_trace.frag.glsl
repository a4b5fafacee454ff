/* Tracing an ADF operation stack's combined field (adf_addon/fields/stack.py), live: each operand is its stored
 * pack in the shared textures (adf_addon/gpu/stack_pack.py), read in its own object space through
 * stack.op_to_u, so moving an operand or scrubbing a step's number redraws without a rebuild. The generated
 * bodies before this one (adf_addon/shading/stack_program.py) hold the query library for any operand and
 * stack_field(p), the steps unrolled, reading only the operands a point depends on.
 *
 * Space: the stack's u space, the unit cube of the combined field's bounding cube (stack.stack_f.x mesh units
 * across, in the base object's space); params is the single-ADF tracer's block, for that cube.
 *
 * The combined field is a lower bound of the distance to the combined surface (every step is 1-Lipschitz, and an
 * operand far from its box is replaced by a lower bound), so a sphere step params.step_scale * f is safe. Where
 * stack_field says one operand is the field for a stretch of the ray, that operand's leaf is solved for the hit
 * (stack_leaf_solve, the single-ADF tracer's leaf solve); elsewhere (a blend's fillet, a cut's wall) the ray
 * takes sphere steps, relaxed where the field falls slowly, and a ray grazing a wall takes many, so the host gives
 * the stack STACK_ITERATIONS times the iteration cap (adf_addon/shading/stack_params.py). A hit is where f - iso
 * comes within eps; a ray that starts inside (the near plane cuts the solid) hits at once. Rays search only the
 * boxes of the operands that are not cutters, and operands whose boxes a ray misses cost it no texture fetch
 * (stack_begin_ray). Views: shaded, iterations (the heat map), levels (the level of the leaf of the operand
 * nearest its own surface), normals (that leaf's gradient, or the combined field's central differences). */

const int STACK_HIT = 1;
const int STACK_MISS = 2;
const int STACK_CAPPED = 3;

/* The field at a point near the ray's end: bounded by the ray's last reads (t: a parameter at least as far
 * from each read as the point is), on copies of them, so the four points do not bound one another. */
float stack_field_near(vec3 p, float t, int meets, inout int probes, float cv_in[STACK_N], float ct_in[STACK_N])
{
  float cv[STACK_N] = cv_in;
  float ct[STACK_N] = ct_in;
  int level;
  StackSole one;
  return stack_field(p, t, meets, probes, level, cv, ct, one);
}

/* Where the field is one operand's (a leaf of it, less a shift) along the ray from t: the first point in that
 * leaf, before the steps' decision may change (one.reach) and the ray's end (t1), where it reaches the hit
 * threshold g_hit (mesh units, iso + eps). Returns that point's parameter, or -1 and in t_clear the end of the
 * span, clear of any hit, and in g_clear the field there less iso. The single-ADF tracer's leaf solve (lib/adf_leaf.glsl). */
float stack_leaf_solve(StackSole one, vec3 ro, vec3 rd, float t, float t1, float g_hit, float tol,
                       out float t_clear, out float g_clear)
{
  int i = one.operand;
  vec3 o = (stack.op_to_u[i] * vec4(ro, 1.0)).xyz;
  vec3 d = (stack.op_to_u[i] * vec4(rd, 0.0)).xyz;
  vec3 sgn = vec3(greaterThanEqual(d, vec3(0.0))) * 2.0 - 1.0;
  vec3 inv_d = 1.0 / (sgn * max(abs(d), vec3(1e-20)));
  float cells = float(1 << one.level);
  vec3 u = o + t * d;
  vec3 cell = vec3(adf_leaf_cell(i, u, one.level));
  vec2 span = adf_cell_span(i, o, inv_d, cell / cells, 1.0 / cells);
  float b = min(min(span.y, t + one.reach), t1);
  t_clear = -1.0;
  g_clear = 0.0;
  if (b <= t || any(lessThan(u, vec3(0.0))) || any(greaterThan(u, vec3(1.0)))) {
    return -1.0; /* no span (or outside the operand's cube, where its field is not the leaf's) */
  }
  float scale = stack.op_f[i].z;
  float level = (g_hit + one.shift) / scale; /* the operand's own field at the hit threshold */
  vec3 tb = (o + b * d) * cells - cell;
  vec4 lo = one.sign * one.lo; /* the field's own sign: a cutter's leaf negated */
  vec4 hi = one.sign * one.hi;
  vec4 corner_min = min(lo, hi);
  if (min(min(corner_min.x, corner_min.y), min(corner_min.z, corner_min.w)) > level) {
    /* every corner above the threshold: nothing in this leaf (the trilinear is within its corners) */
    t_clear = b;
    g_clear = trilinear(lo, hi, clamp(tb, 0.0, 1.0)) * scale - one.shift - params.iso;
    return -1.0;
  }
  vec4 c = adf_leaf_cubic(i, lo, hi, u * cells - cell, tb);
  c.x -= level;
  float s = adf_cubic_first_root(i, c, tol / scale);
  if (s >= 0.0) {
    return t + s * (b - t);
  }
  t_clear = b;
  g_clear = (adf_cubic_value(i, c, 1.0) + level) * scale - one.shift - params.iso;
  return -1.0;
}

void main()
{
  vec3 ro, rd;
  float t0, t1;
  tracer_ray(ro, rd, t0, t1); /* lib/ray.glsl */
  float size = stack.stack_f.x;
  float inv_size = 1.0 / size;
  float eps = max(params.eps, 4.0e-7 * size);
  int meets = stack_begin_ray(ro, rd, t0, t1);
  float cv[STACK_N]; /* each operand's last value along the ray, and where: stack_field's shortcut */
  float ct[STACK_N];
  for (int k = 0; k < STACK_N; ++k) {
    cv[k] = 0.0;
    ct[k] = -1.0e30; /* never read: its bound is everything */
  }
  int probes = 0;
  int iterations = 0;
  int level = 0;
  int status = STACK_CAPPED;
  float t = t0;
  /* Relaxed steps where the field falls slowly along the ray (a grazing ray), after Keinert et al. 2014: the
   * step is omega times the sphere, omega from the slope seen over the last step (1 head-on, towards 1.9 when
   * grazing). A relaxed step stands only if the spheres at both of its ends cover it and it did not land inside
   * the solid; otherwise the ray goes back to the plain step's end and takes plain steps from there on. */
  bool relaxing = params.relax != 0;
  StackSole last; /* the last step's sole operand: a hit there takes its normal from that leaf */
  last.operand = -1;
  float t_prev = t;
  float g_prev = -1.0;
  float r_prev = 0.0;
  float step = 0.0;
  for (int i = 0; i < params.max_iter; ++i) {
    if (t >= t1) {
      t = t1;
      status = STACK_MISS;
      break;
    }
    iterations = i + 1;
    StackSole one;
    float g = stack_field(ro + t * rd, t, meets, probes, level, cv, ct, one) - params.iso;
    last = one;
    float r = params.step_scale * g * inv_size;
    if (step > r_prev * 1.0001 && (g < -eps || abs(r) + r_prev < step)) {
      t = t_prev + r_prev; /* the relaxed step was not safe: back to the plain step's end */
      step = r_prev;
      relaxing = false;
      continue;
    }
    if (g <= eps) {
      status = STACK_HIT;
      break;
    }
#if STACK_LEAF_SOLVE
    if (one.operand >= 0) { /* one operand's leaf is the field here: solve it, as the single-ADF tracer does */
      float t_clear, g_clear;
      float t_hit = stack_leaf_solve(one, ro, rd, t, t1, params.iso + eps, 0.01 * eps, t_clear, g_clear);
      if (t_hit >= 0.0) {
        t = t_hit;
        status = STACK_HIT;
        break;
      }
      if (t_clear > t) { /* clear to the span's end; then a plain sphere step from there */
        t = t_clear + params.step_scale * max(g_clear, 0.0) * inv_size;
        g_prev = -1.0;
        r_prev = 0.0;
        step = 0.0;
        continue;
      }
    }
#endif
    float slope = g_prev > g ? clamp((g_prev - g) * inv_size / max(t - t_prev, 1e-30), 0.0, 1.0) : 1.0;
    float omega = relaxing && g_prev >= 0.0 ? clamp(1.9 / (1.0 + 0.9 * slope), 1.0, 1.9) : 1.0;
    t_prev = t;
    g_prev = g;
    r_prev = r;
    step = omega * r;
    t += step;
  }

  vec3 p_hit = ro + t * rd;
  vec4 clip = params.u_to_clip * vec4(p_hit, 1.0);
  float depth = clamp(0.5 * (clip.z / clip.w) + 0.5, 0.0, 1.0);
  bool drawn = status == STACK_HIT || (status == STACK_CAPPED && params.view_mode == 1);
  if (!drawn) {
    tracer_miss(p_hit, iterations, probes, status); /* lib/ray.glsl */
    return;
  }
  /* The normal: where one operand's leaf is the field at the hit, that leaf's trilinear gradient (no fetch),
   * carried into stack space by the operand's matrix (transposed); elsewhere (a blend, a shell) the tetrahedron
   * of central differences, four evaluations from the hit's last reads (a point h * sqrt(3) from the hit is
   * within 2h of the ray's parameter there, for their bounds). Loops, not branches: a CPU rasteriser runs
   * both sides of a branch, but a loop only as often as some pixel of its group needs. */
  vec3 n = -rd;
  int evaluations = params.view_mode == 1 ? 0 : 4;
#if STACK_LEAF_SOLVE
  if (last.operand >= 0 && evaluations > 0) {
    int i = last.operand;
    vec3 u = (stack.op_to_u[i] * vec4(p_hit, 1.0)).xyz;
    float cells = float(1 << last.level);
    vec3 local = clamp(u * cells - vec3(adf_leaf_cell(i, u, last.level)), 0.0, 1.0);
    n = last.sign * (transpose(mat3(stack.op_to_u[i])) * trilinear_gradient(last.lo, last.hi, local));
    evaluations = 0;
  }
#endif
  if (evaluations > 0) {
    n = vec3(0.0);
  }
  float h = stack.stack_f.y; /* half the finest cell, stack u */
  for (int j = 0; j < evaluations; ++j) {
    vec3 k = j == 0 ? vec3(1.0, -1.0, -1.0) : (j == 1 ? vec3(-1.0, -1.0, 1.0) :
             (j == 2 ? vec3(-1.0, 1.0, -1.0) : vec3(1.0, 1.0, 1.0)));
    n += k * stack_field_near(p_hit + k * h, t + 2.0 * h, meets, probes, cv, ct);
  }
  float len = length(n);
  n = len > 1e-20 ? n / len : -rd;
  vec3 color;
  if (params.view_mode == 1) {
    color = status == STACK_CAPPED ? PALETTE_CAPPED : palette_iterations(iterations, params.max_iter);
  }
  else if (params.view_mode == 3) {
    color = n * 0.5 + 0.5;
  }
  else {
    color = phong_shade(params.view_mode == 2 ? palette_level(level) : vec3(0.80, 0.78, 0.74), n, -rd);
  }
  frag_color = vec4(color, 1.0);
  frag_stats = vec4(float(iterations), float(probes), depth, float(status));
  frag_hit = vec4(p_hit, float(level));
  gl_FragDepth = depth;
}
