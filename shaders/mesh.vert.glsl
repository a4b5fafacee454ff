/* Reference rasterisation of the source mesh, in the tracer's u space. */

void main()
{
  v_pos = pos;
  v_normal = normal;
  gl_Position = u_to_clip * vec4(pos, 1.0);
}
