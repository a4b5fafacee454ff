/* Full-target quad: one fragment per texel of the point texture. */

void main()
{
  gl_Position = vec4(pos, 0.0, 1.0);
}
