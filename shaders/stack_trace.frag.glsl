/* Tracing an ADF operation stack's combined field (adf_addon/fields/stack.py), live: each operand is its stored
 * pack in the shared textures (adf_addon/gpu/stack_pack.py), read in its own object space through
 * stack.op_to_u, so moving an operand or scrubbing a step's number redraws without a rebuild. The generated
 * bodies before this one (adf_addon/shading/stack_program.py) hold the query library for any operand,
 * stack_trip (the field at a point with at most one read: the steps unrolled, reading only the operands the
 * value depends on) and stack_field (the same with every read at once, for normals).
 *
 * Space: the stack's u space, the unit cube of the combined field's bounding cube (stack.stack_f.x mesh units
 * across, in the base object's space); params is the single-ADF tracer's block, for that cube.
 *
 * The combined field is a lower bound of the distance to the combined surface (every step is 1-Lipschitz, and an
 * operand far from its box is replaced by a lower bound), so a sphere step params.step_scale * f is safe. Each
 * trip of the loop reads at most one operand; while one the value depends on is unread, the next trip stays at
 * the same point (a loop of reads inside this loop cost as much again as a read on llvmpipe). Where stack_trip
 * says one operand is the field for a stretch of the ray, that operand's leaf, kept from its read, is solved for
 * the hit (stack_leaf_solve, the single-ADF tracer's leaf solve); where a stand-in is the field, the ray jumps to
 * the operand's box; elsewhere (a blend's fillet, a cut's wall) it takes sphere steps, relaxed where the field
 * falls slowly, and a ray grazing a wall takes many, so the host gives the stack STACK_ITERATIONS times the
 * iteration cap, counted in trips (adf_addon/shading/stack_params.py). A hit is where f - iso comes within eps;
 * a ray that starts inside (the near plane cuts the solid) hits at once. Rays search only the boxes of the
 * operands that are not cutters, and operands whose boxes a ray misses cost it no texture fetch
 * (stack_begin_ray). Views: shaded, iterations (the heat map: field evaluations, not trips), levels (the level of
 * the leaf the hit reads), normals (that leaf's gradient, or the combined field's central differences). */

const int STACK_HIT = 1;
const int STACK_MISS = 2;
const int STACK_CAPPED = 3;

/* Where the field is one operand's (its leaf, less a shift) along the ray from t: the first point in that leaf,
 * before the steps' decision may change (one.reach) and the ray's end (t1), where it reaches the hit threshold
 * g_hit (mesh units, iso + eps). Returns that point's parameter, or -1 and in t_clear the end of the span, clear
 * of any hit, and in g_clear the field there less iso. The single-ADF tracer's leaf solve (lib/adf_leaf.glsl),
 * on the leaf kept from the read (leaf, one.operand's: no fetch, no set-up). */
float stack_leaf_solve(StackSole one, StackLeaf leaf, float t, float t1, float g_hit, float tol, out float t_clear,
                       out float g_clear)
{
  int i = one.operand;
  float b = min(min(leaf.tb, t + one.reach), t1);
  t_clear = -1.0;
  g_clear = 0.0;
  if (b <= t) {
    return -1.0; /* no span (a point read: outside the operand's cube, where its field is not the leaf's) */
  }
  float scale = stack.op_f[i].z;
  float level = (g_hit + one.shift) / scale; /* the operand's own field at the hit threshold */
  vec3 ta = clamp(leaf.l0 + t * leaf.l1, 0.0, 1.0);
  vec3 tb = clamp(leaf.l0 + b * leaf.l1, 0.0, 1.0);
  vec4 lo = one.sign * leaf.lo; /* the field's own sign: a cutter's leaf negated */
  vec4 hi = one.sign * leaf.hi;
  vec4 corner_min = min(lo, hi);
  if (min(min(corner_min.x, corner_min.y), min(corner_min.z, corner_min.w)) > level) {
    /* every corner above the threshold: nothing in this leaf (the trilinear is within its corners) */
    t_clear = b;
    g_clear = trilinear(lo, hi, tb) * scale - one.shift - params.iso;
    return -1.0;
  }
  vec4 c = adf_leaf_cubic(i, lo, hi, ta, tb);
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
  vec2 enter[STACK_N]; /* where the ray enters and leaves each operand's box */
  int meets = stack_begin_ray(ro, rd, t0, t1, enter);
  vec4 span[STACK_N]; /* what the ray keeps of its reads: stack_trip */
  vec2 at[STACK_N];
  StackLeaf kept;
  stack_empty_state(span, at, kept);
  int probes = 0;
  int iterations = 0;
  int level = 0;
  int status = STACK_CAPPED;
  float t = t0;
#if STACK_LEAF_SOLVE
  /* Where the cone pass (stack_cone) found this pixel's block clear of the surface: the ray starts there (0, or
   * less than t0: no start). Not with sheet operands (stack_program.uses_cone). */
  ivec2 block = ivec2((gl_FragCoord.xy - params.viewport.xy) / float(STACK_BLOCK));
  t = max(t0, texelFetch(stack_start, clamp(block, ivec2(0), textureSize(stack_start, 0) - 1), 0).x);
#endif
  /* Relaxed steps where the field falls slowly along the ray (a grazing ray), after Keinert et al. 2014: the
   * step is omega times the sphere, omega from the slope seen over the last step (1 head-on, towards 1.9 when
   * grazing). A relaxed step stands only if the spheres at both of its ends cover it and it did not land inside
   * the solid; otherwise the ray goes back to the plain step's end and takes plain steps from there on. */
  bool relaxing = params.relax != 0;
  /* The last step's sole operand and its sign: a hit there takes its normal from that operand's leaf, the one
   * kept (a hit ends the trip that read it). */
  int last_operand = -1;
  float last_sign = 1.0;
  float t_prev = t;
  float g_prev = -1.0;
  float r_prev = 0.0;
  float step = 0.0;
  for (int trip = 0; trip < params.max_iter; ++trip) {
    if (t >= t1) {
      t = t1;
      status = STACK_MISS;
      break;
    }
    StackSole one;
    int pending;
    float g = stack_trip(ro, rd, t, meets, enter, probes, level, span, at, kept, one, pending) - params.iso;
    if (pending != 0) {
      continue; /* another operand to read at this point: the next trip */
    }
    iterations += 1;
    last_operand = one.operand;
    last_sign = one.sign;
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
    if (one.floor - params.iso > eps && one.reach > 0.0) {
      /* The field is a stand-in's, above any hit up to its box or until the decision changes: jump there (or
       * take the sphere step, where it is longer). */
      t += max(one.reach, params.step_scale * g * inv_size);
      g_prev = -1.0;
      r_prev = 0.0;
      step = 0.0;
      continue;
    }
#if STACK_LEAF_SOLVE
    if (one.operand >= 0) { /* one operand's leaf is the field here: solve it, as the single-ADF tracer does */
      float t_clear, g_clear;
      float t_hit = stack_leaf_solve(one, kept, t, t1, params.iso + eps, 0.01 * eps, t_clear, g_clear);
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
    tracer_miss(p_hit, iterations, probes, status); /* lib/miss.glsl */
    return;
  }
  /* The normal: where one operand's leaf is the field at the hit, that leaf's trilinear gradient (no fetch),
   * carried into stack space by the operand's matrix (transposed). Elsewhere (a blend, a seam) the operands'
   * own gradients through the steps, one read each (stack_gradient); with sheet operands, whose field is not
   * their corners' trilinear, the tetrahedron of central differences instead, four evaluations from the hit's
   * last reads (a point h * sqrt(3) from the hit is within 2h of the ray's parameter there, for their bounds).
   * Loops, not branches: a CPU rasteriser runs both sides of a branch, but a loop only as often as some pixel
   * of its group needs. And only one of the two compiled in: llvmpipe pays for code it never runs (the
   * differences, compiled in beside the gradients, cost 12 % of a 4-operand frame; measured). */
  vec3 n = -rd;
  bool shade = params.view_mode != 1;
  /* the bounds of every operand near the hit, from its span (stack_trip): at the span's end nearest the hit,
   * within its corners' range */
  float cv[STACK_N];
  float cr[STACK_N];
  float ct[STACK_N];
  stack_hit_bounds(t, span, cv, cr, ct);
#if STACK_LEAF_SOLVE
  if (shade && last_operand >= 0) {
    int i = last_operand;
    vec3 local = clamp(kept.l0 + t * kept.l1, 0.0, 1.0);
    n = last_sign * (transpose(mat3(stack.op_to_u[i])) * trilinear_gradient(kept.lo, kept.hi, local));
  }
  for (int once = 0; once < (shade && last_operand < 0 ? 1 : 0); ++once) {
    n = stack_gradient(p_hit, t, meets, probes, cv, cr, ct).yzw;
  }
#else
  int evaluations = shade ? 4 : 0;
  n = shade ? vec3(0.0) : n;
  float h = stack.stack_f.y; /* half the finest cell, stack u */
  for (int j = 0; j < evaluations; ++j) {
    vec3 k = j == 0 ? vec3(1.0, -1.0, -1.0) : (j == 1 ? vec3(-1.0, -1.0, 1.0) :
             (j == 2 ? vec3(-1.0, 1.0, -1.0) : vec3(1.0, 1.0, 1.0)));
    n += k * stack_field(p_hit + k * h, t + 2.0 * h, meets, probes, cv, cr, ct);
  }
#endif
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
