/* The end of a ray that drew nothing, for the tracers (trace, stack_trace, the render benchmark's sphere march):
 * they write three outputs (colour, statistics, hit) and read params.keep_misses of their TraceParams block. */

/* A ray that drew nothing: discarded, or (params.keep_misses, the headless statistics pass) recorded without
 * colour at the far depth. The caller returns right after. */
void tracer_miss(vec3 p_end, int iterations, int probes, int status)
{
  if (params.keep_misses == 0) {
    discard;
  }
  frag_color = vec4(0.0);
  frag_stats = vec4(float(iterations), float(probes), 1.0, float(status));
  frag_hit = vec4(p_end, -1.0);
  gl_FragDepth = 1.0;
}
