/* Evaluates the GLSL reconstruction at arbitrary points, one per fragment:
 * texel (x, y) of `points` holds point y * points_width + x in u space.
 * Matches the CPU sample(): points outside the cube are clamped onto it and
 * their distance to the cube is added; the gradient is the clamped point's. */

void main()
{
  ivec2 texel = ivec2(gl_FragCoord.xy);
  if (texel.y * points_width + texel.x >= point_count) {
    discard;
  }
  vec3 u = texelFetch(points, texel, 0).xyz;
  vec3 uc = clamp(u, 0.0, 1.0);
  float outside = length(u - uc) * adf_size;
  int level = 1; /* the query's resume level: start of a fresh ray */
  int leaf_level = 0;
  int probes = 0;
  float d = adf_distance(uc, level, leaf_level, probes) + outside;
  int level_g = 1;
  vec3 g = adf_gradient(uc, level_g, probes);
  frag_distance = vec4(d, float(leaf_level), float(probes), 1.0);
  frag_gradient = vec4(g, 0.0);
}
