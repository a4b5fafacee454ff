/* The stack tracer's cone pass (stack_cone.program.json): one fragment per STACK_BLOCK x STACK_BLOCK block of the
 * frame, drawn over the whole coarse target, marches the block's central ray with a cone that holds every ray of
 * the block, and writes how far all of them are clear of the surface; stack_trace.frag.glsl starts each ray of the
 * block there. The march is the stack's, with the same generated stack_trip (adf_addon/shading/stack_program.py).
 *
 * Why it is safe. The block's rays leave the near plane from points within a of the central ray's origin, in
 * directions within b of its direction (a, b: from the ray through the block's corner), so at parameter t each
 * is within r(t) = a + b t of the central ray's point p(t). The combined field g at p(t) is a lower bound of the
 * distance to the surface (every step is 1-Lipschitz), so the ball of radius R = step_scale * g around p(t) holds
 * no surface; a step of (R - r(t)) / (1 + b) keeps every ray's stretch inside that ball. Where R no longer exceeds
 * STACK_CONE_STOP * r(t) the cone is about to touch the surface: every ray of the block is clear up to there.
 *
 * Why it pays. On a CPU rasteriser (llvmpipe) a 4 x 4 tile of pixels runs as long as its longest ray, and most of
 * the stack's rays spend their first trips reaching the surface: stand-in jumps into the operands' boxes and
 * sphere steps through empty space. One ray per block takes those trips for sixteen. */

void main()
{
  vec2 block = floor(gl_FragCoord.xy);
  vec2 centre = params.viewport.xy + float(STACK_BLOCK) * (block + 0.5);
  vec3 ro, rd, rc, dc;
  float far_plane, far_corner;
  camera_ray_at(centre, ro, rd, far_plane);
  camera_ray_at(centre + 0.5 * float(STACK_BLOCK), rc, dc, far_corner); /* the block's corner: its farthest ray */
  float a = 1.0001 * length(rc - ro);
  float b = 1.0001 * length(dc - rd);
  frag_start = vec4(0.0);
  float t_enter, t_exit;
  if (!intersect_box(ro, rd, vec3(0.0), vec3(1.0), t_enter, t_exit)) {
    return; /* no start: the block's rays begin where they enter the cube */
  }
  float t1 = min(t_exit, far_plane);
  float inv_size = 1.0 / stack.stack_f.x;
  float t_begin = 0.0;
  vec2 enter[STACK_N];
  int meets = stack_begin_ray(ro, rd, t_begin, t1, enter);
  vec4 span[STACK_N]; /* what the ray keeps of its reads: stack_trip */
  vec2 at[STACK_N];
  StackLeaf kept;
  stack_empty_state(span, at, kept);
  int probes = 0;
  int level = 0;
  /* From the near plane: the cube's entry is the central ray's, not every ray's. Outside every operand's box the
   * field is its stand-in (no fetch), so the first trips are long. */
  float t = 0.0;
  for (int trip = 0; trip < STACK_CONE_TRIPS; ++trip) {
    if (t >= t1) {
      break;
    }
    StackSole one;
    int pending;
    float g = stack_trip(ro, rd, t, meets, enter, probes, level, span, at, kept, one, pending) - params.iso;
    if (pending != 0) {
      continue; /* another operand to read at this point */
    }
    float r_ball = params.step_scale * g * inv_size;
    float r_cone = a + b * t;
    if (r_ball <= STACK_CONE_STOP * r_cone) {
      break;
    }
    t += (r_ball - r_cone) / (1.0 + b);
  }
  frag_start = vec4(max(min(t, t1), 0.0), 0.0, 0.0, 0.0);
}
