/* Phong shading with a headlight: the light sits at the eye, so every visible
 * point is lit and no scene light has to be configured for a preview. */

vec3 phong_shade(vec3 base, vec3 normal, vec3 to_eye)
{
  vec3 n = normalize(normal);
  vec3 v = normalize(to_eye);
  /* Two-sided: open meshes and rays starting inside show their far side lit too. */
  if (dot(n, v) < 0.0) {
    n = -n;
  }
  float diffuse = max(dot(n, v), 0.0);
  vec3 r = reflect(-v, n);
  float specular = pow(max(dot(r, v), 0.0), 40.0);
  return base * (0.18 + 0.72 * diffuse) + vec3(0.22 * specular);
}
