/* The camera ray of a fragment and its slab test against a box: shared by the tracers (trace, stack_trace).
 * Both read params.clip_to_u and params.viewport of their TraceParams block. */

/* Ray through this fragment in u space: origin on the near plane, unit direction. */
void camera_ray(out vec3 origin, out vec3 direction, out float t_far_plane)
{
  vec2 ndc = 2.0 * (gl_FragCoord.xy - params.viewport.xy) / params.viewport.zw - 1.0;
  vec4 near_h = params.clip_to_u * vec4(ndc, -1.0, 1.0);
  vec4 far_h = params.clip_to_u * vec4(ndc, 1.0, 1.0);
  origin = near_h.xyz / near_h.w;
  vec3 span = far_h.xyz / far_h.w - origin;
  t_far_plane = length(span);
  direction = span / t_far_plane;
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
