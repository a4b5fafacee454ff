/* Same headlight Phong as the tracer, so the two images compare directly. */

void main()
{
  /* eye.w = 1: perspective, eye.xyz is the eye point; eye.w = 0: orthographic, eye.xyz points to the eye. */
  vec3 to_eye = eye.xyz - v_pos * eye.w;
  vec3 n = length(v_normal) > 1e-20 ? v_normal : to_eye;
  frag_color = vec4(phong_shade(vec3(0.80, 0.78, 0.74), n, to_eye), 1.0);
  frag_hit = vec4(v_pos, 1.0);
}
