/* The camera ray of a fragment and its slab test against a box: shared by the tracers (trace, stack_trace, the
 * render benchmark's sphere march) and the stack's cone pass (stack_cone). They read params.clip_to_u,
 * params.viewport and params.box_lo/box_hi of their TraceParams block; lib/miss.glsl ends a ray that drew
 * nothing. */

/* Ray through the window point frag (pixels, as gl_FragCoord) in u space: origin on the near plane, unit
 * direction. */
void camera_ray_at(vec2 frag, out vec3 origin, out vec3 direction, out float t_far_plane)
{
  vec2 ndc = 2.0 * (frag - params.viewport.xy) / params.viewport.zw - 1.0;
  vec4 near_h = params.clip_to_u * vec4(ndc, -1.0, 1.0);
  vec4 far_h = params.clip_to_u * vec4(ndc, 1.0, 1.0);
  origin = near_h.xyz / near_h.w;
  vec3 span = far_h.xyz / far_h.w - origin;
  t_far_plane = length(span);
  direction = span / t_far_plane;
}

/* Ray through this fragment. */
void camera_ray(out vec3 origin, out vec3 direction, out float t_far_plane)
{
  camera_ray_at(gl_FragCoord.xy, origin, direction, t_far_plane);
}

/* Slab test against the box [lo, hi]: INTERSECT_AABB of Algorithm 4.1. */
bool intersect_box(vec3 origin, vec3 direction, vec3 lo, vec3 hi, out float t_enter, out float t_exit)
{
  /* Zero components would divide by zero; a tiny same-signed value keeps the slabs finite. */
  vec3 sgn = vec3(greaterThanEqual(direction, vec3(0.0))) * 2.0 - 1.0;
  vec3 inv = 1.0 / (sgn * max(abs(direction), vec3(1e-12)));
  vec3 ta = (lo - origin) * inv;
  vec3 tb = (hi - origin) * inv;
  vec3 near_t = min(ta, tb);
  vec3 far_t = max(ta, tb);
  t_enter = max(max(near_t.x, near_t.y), near_t.z);
  t_exit = min(min(far_t.x, far_t.y), far_t.z);
  return t_exit > max(t_enter, 0.0);
}

/* The fragment's ray and the part of it to search: within the unit cube, the far plane and params.box_lo..box_hi
 * (outside that box the field exceeds the hit threshold: adf_addon/gpu/trace_bounds.py, or a stack's combined
 * box), so a ray starts where it enters the box, not at the padded cube; t1 = t0 for a ray that misses the box
 * (a miss after no query). Discards the fragment where the proxy grazes the cube's edge but the exact ray
 * misses it. */
void tracer_ray(out vec3 ro, out vec3 rd, out float t0, out float t1)
{
  float t_far_plane;
  camera_ray(ro, rd, t_far_plane);
  float t_enter, t_exit;
  if (!intersect_box(ro, rd, vec3(0.0), vec3(1.0), t_enter, t_exit)) {
    discard;
  }
  t0 = max(t_enter, 0.0);
  t1 = min(t_exit, t_far_plane);
  float t_box_enter, t_box_exit;
  if (intersect_box(ro, rd, params.box_lo.xyz, params.box_hi.xyz, t_box_enter, t_box_exit)) {
    t0 = max(t0, t_box_enter);
    t1 = min(t1, t_box_exit);
  }
  else {
    t1 = t0;
  }
}
